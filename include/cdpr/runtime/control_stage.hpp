// The control thread's step (the module that drives the pure Controller): commands from the
// telemetry thread into Controller::submit() with their acknowledgements, the latest
// measurement and the worker's outcomes into Controller::tick(), its requests to the
// ControllerWorker, a state sample to the telemetry thread at the state rate, the watchdog
// heartbeat. No lock, no allocation while running (commands and their acknowledgements
// allocate: that is command handling).
// Threads: the control thread (a test may call step() from its own).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/runtime/controller_worker.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/runtime/scan_sequencer.hpp"
#include "cdpr/runtime/scan_worker.hpp"

namespace cdpr::runtime {

class ControlStage {
 public:
  /// `state_dir`: where an applied calibration and its samples are written ("" = not written).
  /// `scan_capture`: the head camera of `scan` commands (none: they are refused).
  ControlStage(const Config& cfg, const RobotModel& model, control::MotionLink& link, Pipeline& pipeline,
               const std::string& state_dir, bool threaded_worker = true, ScanCaptureFn scan_capture = {});

  /// One control period at now_ns (CLOCK_MONOTONIC).
  void step(std::int64_t now_ns);
  /// Shutdown, once per period after step(): the first call stops the motion; true once the
  /// robot is at rest (or 8 s passed).
  bool shutdown_step(std::int64_t now_ns);

  const control::Controller& controller() const { return ctl_; }

 private:
  void take_commands(double now_s);
  /// A command while a scan runs: stop ends it (and goes to the controller too), estop and clear
  /// go to the controller, motion is refused. Returns true when the command was handled here.
  bool scan_command(double now_s);
  /// A command's answer as acks: refused (done), or accepted and, for stop, estop and clear, done.
  void push_ack(control::CommandKind kind, const control::CommandAck& a);
  void report_finished(const control::ControllerStatus& st);
  void push_state(const control::ControllerStatus& st, std::int64_t t0_ns);
  /// The drift monitor's self-calibration, applied at the first rest with no command running;
  /// dropped when another calibration was applied first.
  void adopt_self_calibration();

  control::MotionLink& link_;
  Pipeline& p_;
  control::Controller ctl_;
  ControllerWorker worker_;
  std::unique_ptr<ScanWorker> scan_worker_;
  ScanSequencer scan_;
  control::ControllerInput input_;
  control::ControllerCommand cmd_;
  std::uint64_t state_every_ = 1;
  std::uint64_t ticks_ = 0;
  std::uint64_t latency_generation_ = 0;
  std::uint64_t used_generation_ = 0;  // the newest measurement a tick read, and when
  std::int64_t used_ns_ = 0;
  std::int64_t reported_finished_ = 0;
  std::uint64_t calibration_generation_ = 0;
  control::CommandKind active_kind_ = control::CommandKind::stop;
  std::int64_t shutdown_deadline_ns_ = -1;
  calib::GeometryCalibration self_calibration_;
  bool self_calibration_pending_ = false;
  std::uint64_t self_calibration_generation_ = 0;  ///< the model generation it corrects
};

}  // namespace cdpr::runtime
