#include "cdpr/runtime/control_stage.hpp"

#include <algorithm>
#include <cmath>

#include "cdpr/io/frame_source.hpp"

namespace cdpr::runtime {

namespace {

constexpr double kStateRate_hz = 100.0;

bool moving_mode(control::Mode m) {
  return m == control::Mode::moving || m == control::Mode::homing || m == control::Mode::calibrating ||
         m == control::Mode::verifying;
}

std::string under(const std::string& dir, const char* name) { return dir.empty() ? "" : dir + "/" + name; }

AckSample make_ack(std::int64_t id, control::CommandKind kind, bool accepted, bool done, bool ok, std::string reason) {
  AckSample a;
  a.id = id;
  a.name = to_string(kind);
  a.accepted = accepted;
  a.done = done;
  a.succeeded = ok;
  a.reason = std::move(reason);
  return a;
}

CalibrationSample calibration_sample(const control::Controller& ctl, std::string source, bool applied, std::string reason) {
  CalibrationSample s;
  s.source = std::move(source);
  s.applied = applied;
  s.reason = std::move(reason);
  s.robot = ctl.model().robot();
  s.drives = ctl.model().drives();
  for (int i = 0; i < kCables; ++i) s.length_at_zero_steps_mm[static_cast<std::size_t>(i)] = ctl.model().length_at_zero_steps_mm()[i];
  if (const auto& cal = ctl.last_calibration(); cal && (s.source == "calibrated" || s.source == "self-calibration")) {
    if (!applied) {
      s.robot = cal->robot;
      s.drives = cal->drives;
      if (cal->drives.length_at_zero_steps_mm) s.length_at_zero_steps_mm = *cal->drives.length_at_zero_steps_mm;
    }
    s.sigma = cal->sigma;
    s.residual_rms_mm = cal->rms_mm;
    s.samples_used = cal->samples;
    s.samples_rejected = static_cast<int>(cal->rejected_rows.size());
  }
  return s;
}

}  // namespace

ControlStage::ControlStage(const Config& cfg, const RobotModel& model, control::MotionLink& link, Pipeline& pipeline,
                           const std::string& state_dir, bool threaded_worker, ScanCaptureFn scan_capture)
    : link_(link),
      p_(pipeline),
      ctl_(controller_options(cfg), model, link, under(state_dir, "calibration.yaml"), under(state_dir, "calibration_samples.csv")),
      worker_(threaded_worker),
      scan_worker_(scan_capture ? std::make_unique<ScanWorker>(std::move(scan_capture), threaded_worker) : nullptr),
      scan_(cfg.scan, scan_worker_.get()),
      state_every_(static_cast<std::uint64_t>(std::max(1.0, std::round(cfg.control.loop_rate_hz / kStateRate_hz)))) {
  const std::string source = cfg.calibration_file.empty() ? std::string("nominal") : "file:" + cfg.calibration_file;
  (void)p_.calibrations.try_push(calibration_sample(ctl_, source, true, ""));
}

bool ControlStage::scan_command(double now_s) {
  using control::CommandKind;
  if (cmd_.kind == CommandKind::scan) {
    const control::CommandAck a = scan_.start(cmd_, ctl_, now_s);
    (void)p_.acks.try_push(make_ack(cmd_.id, cmd_.kind, a.accepted, !a.accepted, false, a.reason));
    return true;
  }
  if (!scan_.active()) return false;
  if (cmd_.kind == CommandKind::stop) {
    scan_.request_stop();
    return false;  // the controller stops the scan's goto
  }
  if (cmd_.kind == CommandKind::estop || cmd_.kind == CommandKind::clear) return false;
  (void)p_.acks.try_push(make_ack(cmd_.id, cmd_.kind, false, true, false, std::string(to_string(cmd_.kind)) + " refused: busy: scanning; send stop first"));
  return true;
}

void ControlStage::take_commands(double now_s) {
  while (p_.commands.try_pop(cmd_)) {
    if (scan_command(now_s)) continue;
    const control::CommandAck a = ctl_.submit(cmd_, now_s);
    if (a.deferred) continue;  // answered by push_deferred_ack() on a later step
    push_ack(cmd_.kind, a);
  }
}

void ControlStage::push_ack(control::CommandKind kind, const control::CommandAck& a) {
  using control::CommandKind;
  const bool immediate = kind == CommandKind::stop || kind == CommandKind::estop || kind == CommandKind::clear;
  if (!a.accepted) {
    (void)p_.acks.try_push(make_ack(a.id, kind, false, true, false, a.reason));
    return;
  }
  (void)p_.acks.try_push(make_ack(a.id, kind, true, false, false, ""));
  if (immediate) {
    (void)p_.acks.try_push(make_ack(a.id, kind, true, true, true, ""));
  } else {
    active_kind_ = kind;
  }
}

void ControlStage::report_finished(const control::ControllerStatus& st) {
  if (ScanSequencer::internal_id(st.finished_id)) {
    reported_finished_ = st.finished_id;  // a scan's goto: the scan reports its own progress
  } else if (st.finished_id != 0 && st.finished_id != reported_finished_) {
    reported_finished_ = st.finished_id;
    AckSample a;
    a.id = st.finished_id;
    a.name = to_string(active_kind_);
    a.accepted = true;
    a.done = true;
    a.succeeded = st.finished_ok;
    a.reason = st.finished_reason;
    // Homing's and a checked goto's camera-measured error after each measurement at rest, a
    // verification's at each pose.
    if (active_kind_ == control::CommandKind::home || active_kind_ == control::CommandKind::go_to ||
        active_kind_ == control::CommandKind::verify) {
      for (int i = 0; i < st.homing.iterations; ++i) a.error_mm.push_back(st.homing.error_mm[static_cast<std::size_t>(i)]);
    }
    (void)p_.acks.try_push(std::move(a));
    if (active_kind_ == control::CommandKind::calibrate) {
      const bool applied = st.calibration_generation != calibration_generation_;
      CalibrationSample c = calibration_sample(ctl_, "calibrated", applied, applied ? "" : st.finished_reason);
      c.timing = st.calibration_timing;
      (void)p_.calibrations.try_push(std::move(c));
    }
  }
  calibration_generation_ = st.calibration_generation;
}

void ControlStage::push_state(const control::ControllerStatus& st, std::int64_t t0_ns) {
  StateSample s;
  s.utime = t0_ns / 1000;
  s.sequence = static_cast<std::int64_t>(ticks_);
  s.mode = st.mode;
  copy_text(s.fault, st.fault_reason);
  s.active_id = st.active_id;
  s.homed = st.homed;
  s.calibration_generation = st.calibration_generation;
  s.commanded_mm = st.commanded_mm;
  s.planned_mm = st.planned_mm;
  s.measured_mm = st.measured_mm;
  s.measured_valid = st.measured_valid;
  s.measured_sigma_mm = st.measured_sigma_mm;
  s.measurement_age_s = st.measurement_age_s;
  s.correction_mm = st.correction_mm;
  const CableLengths lengths = ctl_.model().lengths_mm(st.commanded_mm);
  const control::LinkSnapshot& link_snap = link_.snapshot();
  const MotorSteps reported = ctl_.model().steps_for_axis_mm(link_snap.reported_axis_mm);
  for (std::size_t i = 0; i < kCables; ++i) {
    s.cable_length_mm[i] = lengths[static_cast<int>(i)];
    s.target_steps[i] = st.commanded_steps[i];
    s.reported_steps[i] = reported[i];
  }
  s.reported_valid = link_snap.position_valid;
  if (link_snap.position_valid) {
    // What the board says, beside what the camera measures (after a restart or a reconnect the
    // two are the check that the adopted position is the robot's).
    const ForwardResult f = ctl_.model().forward(ctl_.model().lengths_for_steps(reported), st.commanded_mm);
    s.board_mm = f.pose_mm;
    s.board_valid = f.converged;
  }
  s.loop_time_s = static_cast<double>(io::monotonic_now_ns() - t0_ns) * 1e-9;
  s.frame_generation = used_generation_;
  s.frame_used_ns = used_ns_;
  if (st.measurement_generation != latency_generation_ && st.measured_valid) {
    // The frame this state used for the first time: its age now is the frame-to-state latency.
    latency_generation_ = st.measurement_generation;
    p_.latency_stats.record(st.measurement_age_s);
  }
  if (!p_.states.try_push(s)) p_.states_dropped.fetch_add(1, std::memory_order_relaxed);
}

void ControlStage::step(std::int64_t now_ns) {
  const double now_s = static_cast<double>(now_ns) * 1e-9;
  take_commands(now_s);
  adopt_self_calibration();
  input_.now_s = now_s;
  input_.latest = *p_.measurement.read().value;
  const bool new_frame = input_.latest.generation != used_generation_;
  if (new_frame) {
    used_generation_ = input_.latest.generation;
    used_ns_ = io::monotonic_now_ns();
  }
  const control::ControllerStatus& st = tick_controller(ctl_, worker_, input_);
  // A clear's answer, once the link's clear has ended (the only command answered later).
  if (auto a = ctl_.take_deferred_ack()) push_ack(control::CommandKind::clear, *a);
  p_.mode.store(static_cast<int>(st.mode), std::memory_order_relaxed);
  report_finished(st);
  scan_.step(ctl_, link_, input_.latest, now_s, p_.acks);
  // At the state rate, and at once on the tick that first used a new frame: a client sees a
  // measurement's effect without waiting up to a state period for it.
  if (ticks_++ % state_every_ == 0 || new_frame) push_state(st, now_ns);
}

void ControlStage::adopt_self_calibration() {
  if (!self_calibration_pending_ && p_.self_calibrations.try_pop(self_calibration_)) {
    self_calibration_pending_ = self_calibration_.usable;
    self_calibration_generation_ = ctl_.status().calibration_generation;
  }
  if (!self_calibration_pending_) return;
  if (scan_.active()) return;  // not between a scan's sections: its offsets would mix two models
  if (ctl_.status().calibration_generation != self_calibration_generation_) {
    self_calibration_pending_ = false;  // a calibration came first: this one corrected the old model
    return;
  }
  if (!ctl_.adopt_calibration(self_calibration_)) return;  // busy: at the next rest
  self_calibration_pending_ = false;
  (void)p_.calibrations.try_push(calibration_sample(ctl_, "self-calibration", true, ""));
}

bool ControlStage::shutdown_step(std::int64_t now_ns) {
  if (shutdown_deadline_ns_ < 0) {
    shutdown_deadline_ns_ = now_ns + static_cast<std::int64_t>(8e9);
    control::ControllerCommand stop;
    stop.kind = control::CommandKind::stop;
    (void)ctl_.submit(stop, static_cast<double>(now_ns) * 1e-9);
  }
  const control::LinkSnapshot& ls = link_.snapshot();
  const bool at_rest = !moving_mode(ctl_.status().mode) && !ls.stop_in_progress && !ls.board_moving &&
                       (link_.drained() || ls.fault != control::LinkFault::none);
  return at_rest || now_ns > shutdown_deadline_ns_;
}

}  // namespace cdpr::runtime
