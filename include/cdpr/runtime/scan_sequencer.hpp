// The profile scan on the robot (`cdpr ctl scan PLAN.csv --out DIR`), on the control thread:
// for each section of the plan a goto of the effector (the head rides on it) with the visual
// servo, checked at rest like every goto (one that ends off its target is repeated, at most
// three gotos per section); the section's offset measured by the robot camera (the
// mean of scan.offset_frames effector measurements at rest, projected on the object's axis); for
// each view the rotary axis turned to the view's angle, the board's report awaited, scan.settle_s
// waited, and the ScanWorker asked to grab the head camera's frame and write it with its plan row.
// Progress and the result go out as the command's acknowledgements: one not-done ack per view
// ("view 3/24"), and the done ack with, per section, the measured minus the nominal offset (mm).
// stop, estop or a fault ends the scan: the worker removes what it wrote.
// Threads: the control thread. step() does not allocate (the start, the gotos' planning and the
// done ack do, as every command does).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/control/controller.hpp"
#include "cdpr/runtime/scan_worker.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/runtime/telemetry_samples.hpp"
#include "cdpr/scan/scan_options.hpp"

namespace cdpr::runtime {

class ScanSequencer {
 public:
  /// `worker` null: scan commands are refused (no scan.capture source).
  ScanSequencer(const ScanConfig& cfg, ScanWorker* worker);

  bool active() const { return phase_ != Phase::idle; }
  /// The id of the internal gotos (negative): their ends are not the user's commands.
  static bool internal_id(std::int64_t id) { return id < 0; }
  /// A scan command (its points: offset, angle per row): accepted when idle, the controller can
  /// move and the plan is usable; else the reason.
  control::CommandAck start(const control::ControllerCommand& cmd, const control::Controller& ctl, double now_s);
  /// stop: ends the scan (the controller gets the stop itself).
  void request_stop() { stop_requested_ = true; }
  /// One control period, after the controller's tick.
  void step(control::Controller& ctl, control::MotionLink& link, const control::EffectorMeasurement& latest, double now_s,
            SpscQueue<AckSample>& acks);

 private:
  enum class Phase { idle, beginning, to_section, measuring, turning, settling, grabbing, committing, aborting };

  void next_row(control::Controller& ctl, double now_s);
  /// The goto to the current section (refused: the scan fails).
  void submit_goto(control::Controller& ctl, double now_s);
  /// The phases that wait for the worker (begin, grab, commit, abort): the request handed over,
  /// its outcome taken.
  void worker_step(control::Controller& ctl, double now_s, SpscQueue<AckSample>& acks);
  /// At a section: averages the camera's effector measurements at rest into the section offset.
  void measure(const control::EffectorMeasurement& m, double now_s);
  /// Turns the rotary axis to the row's angle and waits for the board to report it at rest.
  void turn(control::MotionLink& link, const control::LinkSnapshot& snap, double now_s);
  void fail(std::string reason);
  void ack(SpscQueue<AckSample>& acks, bool done, bool ok, std::string reason);
  bool collect(ScanOutcome& o);

  ScanConfig cfg_;
  ScanWorker* worker_;
  Phase phase_ = Phase::idle;
  std::int64_t id_ = 0;                 ///< the scan command's id
  std::uint64_t job_ = 0;
  std::vector<Eigen::Vector2d> rows_;   ///< offset mm, angle deg
  double speed_mm_s_ = 0;
  std::size_t row_ = 0;
  double section_offset_ = 0;           ///< nominal offset of the current section
  std::vector<double> section_errors_;  ///< measured - nominal, per section (capacity reserved at start)
  control::ControllerCommand goto_;
  std::int64_t next_goto_id_ = -1;
  int goto_tries_ = 0;
  double deadline_s_ = 0;
  double settle_until_s_ = 0;
  std::uint64_t last_generation_ = 0;
  Eigen::Vector2d pose_sum_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d pose_sq_ = Eigen::Vector2d::Zero();
  int pose_n_ = 0;
  ScanRequest grab_;
  bool posted_ = false;  ///< the current phase's request is with the worker
  bool stop_requested_ = false;
  std::string fail_reason_;
  bool progress_due_ = false;
};

}  // namespace cdpr::runtime
