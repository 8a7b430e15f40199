#include "cdpr/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cdpr/calib/calibration_file.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/samples.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::control {

namespace {

// "goto 5000 5000 refused: <why>": the refusal names the command as the user gave it.
std::string refusal(const ControllerCommand& cmd, const std::string& why) {
  std::string out = to_string(cmd.kind);
  char buf[32];
  for (double a : cmd.args) {
    std::snprintf(buf, sizeof buf, " %g", a);
    out += buf;
  }
  if (!cmd.text.empty()) out += " " + cmd.text;
  return out + " refused: " + why;
}


}  // namespace

Controller::Controller(const ControllerOptions& cfg, RobotModel model, MotionLink& link, std::string calibration_out,
                       std::string samples_out)
    : cfg_(cfg),
      model_(std::move(model)),
      link_(link),
      loop_(link, cfg.control),
      servo_(cfg.servo),
      calibration_out_(std::move(calibration_out)),
      samples_out_(std::move(samples_out)),
      rest_(cfg.servo.settle_tolerance_sigma, cfg.servo.measurement_sigma_mm, kMinRestFrames,
            cfg.servo.frames_per_measurement) {
  for (int i = 0; i < kCables; ++i) board_steps_per_mm_[static_cast<std::size_t>(i)] = model_.steps_per_mm(i);
  job_motion_ = cfg_.motion;
  status_.commanded_mm = model_.home_mm();
  status_.planned_mm = status_.commanded_mm;
  status_.commanded_steps = model_.steps_for_pose(status_.commanded_mm);
}

std::array<double, kCables> Controller::board_axis_mm(const MotorSteps& steps) const {
  std::array<double, kCables> a{};
  for (std::size_t i = 0; i < kCables; ++i) a[i] = static_cast<double>(steps[i]) / board_steps_per_mm_[i];
  return a;
}

MotorSteps Controller::board_steps(const std::array<double, kCables>& axis_mm) const {
  MotorSteps s{};
  for (std::size_t i = 0; i < kCables; ++i) s[i] = std::llround(axis_mm[i] * board_steps_per_mm_[i]);
  return s;
}

void Controller::to_board_axes(std::vector<CableSegment>& segments) const {
  std::array<double, kCables> prev = link_.snapshot().reported_axis_mm;
  for (CableSegment& s : segments) {
    s.axis_mm = board_axis_mm(s.steps);
    double d2 = 0;
    for (std::size_t k = 0; k < kCables; ++k) d2 += (s.axis_mm[k] - prev[k]) * (s.axis_mm[k] - prev[k]);
    if (d2 > 0 && s.duration_s > 0) s.feed_mm_min = std::sqrt(d2) / s.duration_s * 60.0;
    prev = s.axis_mm;
  }
}

Result<void> Controller::check_can_move() const {
  switch (status_.mode) {
    case Mode::idle:
    case Mode::holding:
      return {};
    case Mode::fault:
      return fail("in fault (" + status_.fault_reason + "): send clear first");
    default:
      return fail(std::string("busy: ") + to_string(status_.mode) + "; send stop first");
  }
}

CommandAck Controller::submit(const ControllerCommand& cmd, double now_s) {
  switch (cmd.kind) {
    case CommandKind::stop:
    case CommandKind::estop:
    case CommandKind::clear:
      return submit_immediate(cmd, now_s);
    default:
      break;
  }
  CommandAck ack{cmd.id, false, {}};
  if (auto ok = check_can_move(); !ok) {
    ack.reason = ok.error().message;
    return ack;
  }
  if (const auto v = command_speed_mm_s(cmd); v && *v > cfg_.motion.max_speed_mm_s) {
    char why[96];
    std::snprintf(why, sizeof why, "speed %g mm/s exceeds motion.max_speed_mm_s (%g)", *v, cfg_.motion.max_speed_mm_s);
    ack.reason = refusal(cmd, why);
    return ack;
  }
  // A verification measures the model itself: no camera correction on the way.
  const bool will_servo = cmd.kind != CommandKind::home && cmd.kind != CommandKind::calibrate &&
                          cmd.kind != CommandKind::verify &&
                          status_.measured_valid && status_.measurement_age_s < cfg_.servo.lost_timeout_s;
  // Paths are planned where the effector is: with the visual correction that is the planned pose
  // (the correction maps it to what the board is told); without it, the commanded pose.
  const Eigen::Vector2d from = will_servo ? status_.planned_mm : status_.commanded_mm;
  Result<Path> path = plan_command(cmd, from);
  if (!path) {
    ack.reason = refusal(cmd, path.error().message);
    return ack;
  }
  if (auto r = start_job(cmd, *path, will_servo, now_s); !r) {
    ack.reason = refusal(cmd, r.error().message);
    return ack;
  }
  ack.accepted = true;
  return ack;
}

CommandAck Controller::submit_immediate(const ControllerCommand& cmd, double now_s) {
  CommandAck ack{cmd.id, true, {}};
  switch (cmd.kind) {
    case CommandKind::stop:
      if (phase_ == Phase::streaming) loop_.request_stop();
      if (status_.mode == Mode::homing || status_.mode == Mode::calibrating || status_.mode == Mode::moving ||
          status_.mode == Mode::verifying) {
        if (phase_ != Phase::streaming) {
          status_.mode = Mode::holding;
          finish(false, "stopped");
        }
      }
      return ack;
    case CommandKind::estop:
      loop_.request_emergency_stop();
      enter_fault("emergency stop");
      return ack;
    default:  // clear
      break;
  }
  ack.accepted = false;
  if (status_.mode != Mode::fault) {
    ack.reason = "nothing to clear: not in fault";
    return ack;
  }
  if (clear_id_ != 0) {
    ack.reason = "fault not cleared: a clear is already running";
    return ack;
  }
  loop_.request_clear_fault();
  loop_.tick(now_s);
  if (loop_.clearing()) {  // the board's reset and unlock take a while: answered by a later tick
    clear_id_ = cmd.id;
    ack.deferred = true;
    return ack;
  }
  return clear_ended(cmd.id);
}

CommandAck Controller::clear_ended(std::int64_t id) {
  CommandAck ack{id, false, {}};
  if (link_.snapshot().fault != LinkFault::none || loop_.state() == MotionLoopState::fault) {
    ack.reason = "fault not cleared: " + (loop_.error().empty() ? link_.snapshot().fault_reason : loop_.error());
    return ack;
  }
  status_.mode = Mode::idle;
  status_.fault_reason.clear();
  // A reset may have lost the position: home again. A board that was only unplugged and came
  // back without a reset kept it (its position is adopted below either way).
  const LinkSnapshot& ls = link_.snapshot();
  const bool position_kept = board_lost_ && ls.reopens > reopens_at_loss_ && !ls.board_was_reset;
  if (!position_kept) status_.homed = false;
  board_lost_ = false;
  pose_synced_ = false;
  ack.accepted = true;
  return ack;
}

Result<Path> Controller::plan_command(const ControllerCommand& cmd, const Eigen::Vector2d& from) {
  const auto at = [&](std::size_t i) { return Eigen::Vector2d(cmd.args[i], cmd.args[i + 1]); };
  const auto approached = [&](Result<Path> p) -> Result<Path> {
    if (!p) return p;
    return with_approach(from, *p);
  };
  switch (cmd.kind) {
    case CommandKind::home:
      return make_line(from, model_.home_mm());
    case CommandKind::go_to:
      return make_line(from, at(0));
    case CommandKind::line:
      return with_approach(from, make_line(at(0), at(2)));
    case CommandKind::circle:
      return approached(make_circle(at(0), cmd.args[2]));
    case CommandKind::square:
      return approached(make_square(at(0), cmd.args[2]));
    case CommandKind::path:
      if (!cmd.points_error.empty()) return fail(cmd.points_error);
      return approached(make_polyline(cmd.points));
    case CommandKind::calibrate: {
      const int count = cmd.args.empty() ? cfg_.servo.calibration_poses : static_cast<int>(cmd.args[0]);
      auto poses = calib::plan_calibration_poses(model_, cfg_.calibration, count, false);
      if (!poses) return fail("cannot plan calibration poses: " + poses.error().message);
      calibration_poses_ = calib::order_for_travel(std::move(*poses), from, model_.home_mm());
      samples_.clear();
      calibration_state_ = 0;
      calibration_returning_ = false;
      lower_offset_mm_ = 0;
      ramp_to_mm_ = arrival_offset_mm();
      return make_line(from, calibration_poses_.front());
    }
    case CommandKind::verify: {
      const int count = cmd.args.empty() ? kDefaultVerifyPoses : static_cast<int>(cmd.args[0]);
      const auto seed = cmd.args.size() > 1 ? static_cast<unsigned>(cmd.args[1]) : 1U;
      auto poses = calib::plan_verification_poses(model_, cfg_.calibration, count, seed, from);
      if (!poses) return fail("cannot plan verification poses: " + poses.error().message);
      verify_poses_ = std::move(*poses);
      return make_line(from, verify_poses_.front());
    }
    default:
      return fail("unsupported command");
  }
}

Result<void> Controller::start_job(const ControllerCommand& cmd, const Path& path, bool will_servo, double now_s) {
  const Mode mode = cmd.kind == CommandKind::home        ? Mode::homing
                    : cmd.kind == CommandKind::calibrate ? Mode::calibrating
                    : cmd.kind == CommandKind::verify    ? Mode::verifying
                                                         : Mode::moving;
  // The visual correction runs during paths when the camera is delivering; homing and
  // calibration measure at rest instead (calibration must record the uncorrected steps).
  servo_during_move_ = will_servo;
  job_motion_ = cfg_.motion;
  if (const auto v = command_speed_mm_s(cmd)) job_motion_.max_speed_mm_s = *v;
  // Calibration travels between poses where no path speed matters: up to its own speed (the
  // planner still keeps every cable within motion.max_cable_speed_mm_s).
  if (cmd.kind == CommandKind::calibrate && cfg_.servo.calibration_travel_speed_mm_s > 0) {
    job_motion_.max_speed_mm_s = cfg_.servo.calibration_travel_speed_mm_s;
  }
  // The job's state is set before the first move starts: a zero-length move ends at once.
  const Mode previous = status_.mode;
  status_.mode = mode;
  status_.active_id = cmd.id;
  status_.finished_reason.clear();
  status_.homing = HomingReport{};
  if (mode == Mode::homing) {
    homing_.emplace(cfg_.servo, model_.home_mm(), model_.home_mm());
  } else {
    homing_.reset();
  }
  arrival_target_mm_.reset();
  if (cmd.kind == CommandKind::go_to && will_servo) arrival_target_mm_ = Eigen::Vector2d(cmd.args[0], cmd.args[1]);
  status_.calibration_pose = 0;
  status_.calibration_poses = mode == Mode::calibrating ? static_cast<int>(calibration_poses_.size()) : 0;
  if (mode == Mode::calibrating) {
    status_.calibration_timing = CalibrationTiming{};
    timed_until_s_ = now_s;
  }
  if (auto r = start_move(path, now_s); !r) {
    status_.mode = previous;
    status_.active_id = 0;
    homing_.reset();
    return r;
  }
  return {};
}

Result<void> Controller::start_move(const Path& path, double now_s) {
  auto traj = Trajectory::plan(model_, job_motion_, path);
  if (!traj) return fail(traj.error().message);
  raw_move_ = false;
  trajectory_.emplace(std::move(*traj));
  trajectory_segments_ = trajectory_->segments();
  if (ramp_to_mm_ && status_.mode == Mode::calibrating) {
    ramp_lower_cables(trajectory_segments_, lower_offset_mm_, *ramp_to_mm_);
    lower_offset_mm_ = *ramp_to_mm_;
  }
  ramp_to_mm_.reset();
  to_board_axes(trajectory_segments_);
  segments_ = trajectory_segments_;
  applied_correction_.assign(segments_.size(), Eigen::Vector2d::Zero());
  start_axis_mm_ = link_.snapshot().reported_axis_mm;
  if (servo_during_move_) {
    const Eigen::Vector2d keep = servo_.correction_mm();
    servo_.reset(now_s);
    servo_.set_correction(keep);
  } else {
    // Moving without the camera in the loop: the board is told the planned poses themselves,
    // so no correction is in effect afterwards either.
    servo_.set_correction(Eigen::Vector2d::Zero());
    status_.correction_mm.setZero();
  }
  refresh_corrections();
  if (segments_.empty()) {  // already there
    phase_ = Phase::none;
    after_move(now_s);
    return {};
  }
  if (auto r = loop_.start(segments_); !r) return r;
  move_start_s_ = now_s;
  phase_ = Phase::streaming;
  if (status_.mode == Mode::calibrating) ++status_.calibration_timing.moves;
  return {};
}

bool Controller::lower_cable(int i) const {
  double mean_y = 0;
  for (const auto& a : model_.robot().anchors_mm) mean_y += a.y() / kCables;
  return model_.robot().anchors_mm[static_cast<std::size_t>(i)].y() > mean_y;  // +y is down
}

MotorSteps Controller::lower_cables_moved(double delta_mm) const {
  CableLengths l = model_.lengths_mm(status_.commanded_mm);
  for (int i = 0; i < kCables; ++i) {
    if (lower_cable(i)) l[i] += delta_mm;
  }
  return model_.steps_for_lengths(l);
}

double Controller::arrival_offset_mm() const {
  return cfg_.servo.calibration_slack_mm > 0 ? -cfg_.servo.calibration_pull_mm : 0.0;
}

void Controller::ramp_lower_cables(std::vector<CableSegment>& segments, double from_mm, double to_mm) const {
  if (segments.empty() || (from_mm == 0 && to_mm == 0)) return;
  const double total_s = segments.back().end_time_s;
  for (CableSegment& s : segments) {
    // Linear in time over the whole move: the extra cable rate stays |to - from| / duration.
    const double f = total_s > 0 ? s.end_time_s / total_s : 1.0;
    CableLengths l = s.lengths_mm;
    for (int i = 0; i < kCables; ++i) {
      if (lower_cable(i)) l[i] += from_mm + f * (to_mm - from_mm);
    }
    s.steps = model_.steps_for_lengths(l);
    s.lengths_mm = model_.lengths_for_steps(s.steps);
  }
}

Result<void> Controller::start_cable_move(const MotorSteps& target, double now_s) {
  CableSegment seg;
  seg.steps = target;
  seg.axis_mm = board_axis_mm(target);
  seg.lengths_mm = model_.lengths_for_steps(target);
  seg.end_pose_mm = status_.commanded_mm;
  const std::array<double, kCables> from = link_.snapshot().reported_axis_mm;
  double d2 = 0;
  for (std::size_t k = 0; k < kCables; ++k) d2 += (seg.axis_mm[k] - from[k]) * (seg.axis_mm[k] - from[k]);
  // By default a quarter of the cable speed limit: the platform swings when a cable goes slack
  // or taut (the measurement after it waits until the frames agree).
  const double configured = cfg_.servo.calibration_cable_speed_mm_s;
  const double speed = std::max(1.0, configured > 0 ? std::min(configured, cfg_.motion.max_cable_speed_mm_s)
                                                    : 0.25 * cfg_.motion.max_cable_speed_mm_s);
  seg.duration_s = std::max(0.05, std::sqrt(d2) / speed);
  seg.end_time_s = seg.duration_s;
  seg.feed_mm_min = std::max(1.0, std::sqrt(d2) / seg.duration_s * 60.0);
  segments_.assign(1, seg);
  applied_correction_.assign(1, Eigen::Vector2d::Zero());
  start_axis_mm_ = from;
  raw_move_ = true;
  raw_target_ = target;
  if (d2 == 0) {
    phase_ = Phase::none;
    status_.commanded_steps = target;
    after_move(now_s);
    return {};
  }
  if (auto r = loop_.start(segments_); !r) return r;
  move_start_s_ = now_s;
  phase_ = Phase::streaming;
  if (status_.mode == Mode::calibrating) ++status_.calibration_timing.cable_moves;
  return {};
}

void Controller::refresh_corrections() {
  if (!trajectory_ || raw_move_) return;
  const auto& planned = trajectory_segments_;
  const std::size_t first = loop_.state() == MotionLoopState::streaming ? loop_.track().segments_queued : 0;
  const std::size_t look = static_cast<std::size_t>(std::max(cfg_.control.max_queued_lines, 1)) + 2;
  const std::size_t last = std::min(segments_.size(), first + look);
  const Eigen::Vector2d corr = servo_during_move_ ? servo_.correction_mm() : Eigen::Vector2d::Zero();
  for (std::size_t i = first; i < last; ++i) {
    CableSegment s = planned[i];
    const Eigen::Vector2d pose = s.end_pose_mm + corr;
    // A correction must never take a target out of the workspace: keep the plan's pose then.
    const bool use = corr.squaredNorm() > 0 && check_pose_geometry(model_, pose).ok;
    if (use) {
      s.steps = model_.steps_for_pose(pose);
      s.lengths_mm = model_.lengths_for_steps(s.steps);
      s.axis_mm = board_axis_mm(s.steps);
    }
    const std::array<double, kCables>& prev = i == 0 ? start_axis_mm_ : segments_[i - 1].axis_mm;
    double d2 = 0;
    for (std::size_t k = 0; k < kCables; ++k) d2 += (s.axis_mm[k] - prev[k]) * (s.axis_mm[k] - prev[k]);
    if (d2 > 0 && s.duration_s > 0) s.feed_mm_min = std::sqrt(d2) / s.duration_s * 60.0;
    segments_[i] = s;
    applied_correction_[i] = use ? corr : Eigen::Vector2d::Zero();
  }
}

void Controller::sync_pose_from_board() {
  const LinkSnapshot& snap = link_.snapshot();
  if (pose_synced_ || !snap.position_valid || phase_ != Phase::none) return;
  const MotorSteps steps = board_steps(snap.reported_axis_mm);
  const ForwardResult f = model_.forward(model_.lengths_for_steps(steps), status_.commanded_mm);
  if (f.converged) {
    status_.commanded_mm = f.pose_mm;
    status_.planned_mm = f.pose_mm;
    status_.commanded_steps = steps;
  }
  pose_synced_ = true;
}

void Controller::account_calibration_time(double now_s) {
  // The interval since the last tick is charged to the phase that last tick left running.
  const double dt = std::max(0.0, now_s - timed_until_s_);
  timed_until_s_ = now_s;
  CalibrationTiming& t = status_.calibration_timing;
  switch (phase_) {
    case Phase::streaming:
      (raw_move_ ? t.cable_s : t.travel_s) += dt;
      break;
    case Phase::settling:
    case Phase::measuring:
      t.rest_s += dt;
      break;
    case Phase::solving:
    case Phase::writing:
      t.solve_s += dt;
      break;
    default:
      t.other_s += dt;
      break;
  }
}

ControllerOutput Controller::tick(const ControllerInput& in) {
  const double now_s = in.now_s;
  if (status_.mode == Mode::calibrating) account_calibration_time(now_s);
  const EffectorMeasurement& m = in.latest;
  const bool fresh = m.generation != status_.measurement_generation;
  if (fresh) {
    status_.measurement_generation = m.generation;
    if (m.found) {
      status_.measured_valid = true;
      status_.measured_mm = m.pose_mm;
      status_.measured_sigma_mm = m.sigma_mm;
    }
  }
  if (status_.measured_valid) status_.measurement_age_s = now_s - m.frame_time_s;

  if (phase_ == Phase::streaming) {
    stream_tick(now_s);
    // The frame shows the robot where the command of (frame time - the board's execution lag)
    // put it: that is the command the servo compares it with.
    if (fresh && m.found && servo_during_move_) {
      servo_.on_measurement(m.frame_time_s - loop_.track().execution_lag_s, m.pose_mm, now_s);
    }
  } else {
    loop_.tick(now_s);  // keeps the link serviced (status polling, replies)
  }
  if (clear_id_ != 0 && !loop_.clearing()) {
    deferred_ack_ = clear_ended(clear_id_);
    clear_id_ = 0;
  }
  if (status_.mode != Mode::fault && link_.snapshot().fault != LinkFault::none) {
    enter_fault(link_.snapshot().fault_reason);
  } else {
    sync_pose_from_board();
    switch (phase_) {
      case Phase::settling:
      case Phase::measuring:
        measure_tick(m, now_s);
        break;
      case Phase::solving:
        if (in.solved && in.solved->id == awaited_id_) on_solved(in.solved->result);
        break;
      case Phase::writing:
        if (in.calibration_written && in.calibration_written->id == awaited_id_) on_written(in.calibration_written->result);
        break;
      default:
        break;
    }
  }
  ControllerOutput out{status_, std::move(requests_)};
  requests_ = ControllerRequests{};
  return out;
}

void Controller::measure_tick(const EffectorMeasurement& m, double now_s) {
  Eigen::Vector2d mean;
  double sigma = 0;
  if (collect_measurement(m, now_s, mean, sigma)) {
    after_measurement(mean, sigma, true, now_s);
  } else if (now_s > measure_deadline_s_) {
    after_measurement(Eigen::Vector2d::Zero(), 0, false, now_s);
  }
}

void Controller::on_solved(const Result<calib::GeometryCalibration>& result) {
  phase_ = Phase::none;
  status_.mode = Mode::holding;
  if (!result) {
    finish(false, "calibration failed: " + result.error().message);
    return;
  }
  last_calibration_ = *result;
  if (!samples_out_.empty()) {
    requests_.samples = FileWriteRequest{++last_request_id_, samples_out_, calib::format_samples_csv(samples_)};
  }
  auto estimate = RobotModel::create(result->robot, result->drives);
  if (!estimate) {
    finish(false, "calibration not applied: " + estimate.error().message);
    return;
  }
  double change = 0;
  for (int i = 0; i < kCables; ++i) {
    const auto k = static_cast<std::size_t>(i);
    change = std::max(change, (estimate->robot().anchors_mm[k] - model_.robot().anchors_mm[k]).norm());
  }
  status_.calibration_change_mm = change;
  if (!result->usable) {
    std::string why = "calibration not applied:";
    for (const auto& r : result->reasons) why += " " + r + ";";
    finish(false, why);
    return;
  }
  if (calibration_out_.empty()) {
    apply_calibration(std::move(*estimate));
    return;
  }
  auto text = calib::format_calibration_yaml(*result);
  if (!text) {
    finish(false, "calibration not applied: " + text.error().message);
    return;
  }
  // Applied once the file is on disk: still calibrating until then, so nothing else can start.
  requests_.calibration = FileWriteRequest{++last_request_id_, calibration_out_, std::move(*text)};
  awaited_id_ = last_request_id_;
  written_model_.emplace(std::move(*estimate));
  status_.mode = Mode::calibrating;
  phase_ = Phase::writing;
}

void Controller::on_written(const Result<void>& result) {
  phase_ = Phase::none;
  status_.mode = Mode::holding;
  std::optional<RobotModel> estimate = std::move(written_model_);
  written_model_.reset();
  if (!result) {
    finish(false, "calibration not applied: " + result.error().message);
    return;
  }
  apply_calibration(std::move(*estimate));
}

bool Controller::adopt_calibration(const calib::GeometryCalibration& calibration) {
  if (!calibration.usable || phase_ != Phase::none || status_.active_id != 0) return false;
  if (status_.mode != Mode::idle && status_.mode != Mode::holding) return false;
  auto estimate = RobotModel::create(calibration.robot, calibration.drives);
  if (!estimate) return false;
  last_calibration_ = calibration;
  use_model(std::move(*estimate));
  ++status_.calibration_generation;
  // Nothing waits for the file: the model is already in use, and a failed write leaves the
  // previous file (the next calibration or self-calibration writes it again).
  if (!calibration_out_.empty()) {
    if (auto text = calib::format_calibration_yaml(calibration)) {
      requests_.calibration = FileWriteRequest{++last_request_id_, calibration_out_, std::move(*text)};
    }
  }
  return true;
}

void Controller::apply_calibration(RobotModel estimate) {
  use_model(std::move(estimate));
  status_.homed = false;
  ++status_.calibration_generation;
  finish(true, "");
}

void Controller::stream_tick(double now_s) {
  if (servo_during_move_ && servo_.lost(now_s)) {
    loop_.request_stop();
    loop_.tick(now_s);
    enter_fault("landmarks lost for more than " + std::to_string(cfg_.servo.lost_timeout_s) + " s while moving");
    return;
  }
  if (servo_during_move_ && servo_.saturated()) {
    loop_.request_stop();
    loop_.tick(now_s);
    enter_fault("visual correction exceeds servo.max_correction_mm: the model is far off, calibrate");
    return;
  }
  refresh_corrections();
  loop_.tick(now_s);
  if (raw_move_) {
    check_move_ended(now_s);
    return;
  }
  const double elapsed = loop_.track().elapsed_s;
  const TrajectorySample smp = trajectory_->sample(elapsed);
  const std::size_t idx = std::min(trajectory_->segment_index_at(elapsed), segments_.size() - 1);
  status_.planned_mm = smp.pose_mm;
  status_.commanded_mm = smp.pose_mm + applied_correction_[idx];
  status_.commanded_steps = segments_[idx].steps;
  status_.correction_mm = servo_during_move_ ? servo_.correction_mm() : status_.correction_mm;
  if (servo_during_move_) servo_.record(now_s, status_.planned_mm, status_.commanded_mm);
  check_move_ended(now_s);
}

void Controller::check_move_ended(double now_s) {
  switch (loop_.state()) {
    case MotionLoopState::done:
      phase_ = Phase::none;
      if (raw_move_) {
        status_.commanded_steps = raw_target_;
      } else {
        status_.planned_mm = trajectory_->path().end_mm();
        status_.commanded_mm = status_.planned_mm + applied_correction_.back();
        status_.commanded_steps = segments_.back().steps;
      }
      after_move(now_s);
      break;
    case MotionLoopState::stopped:
      phase_ = Phase::none;
      pose_synced_ = false;  // re-read where the board stopped
      status_.mode = Mode::holding;
      finish(false, "stopped");
      break;
    case MotionLoopState::fault:
      enter_fault(loop_.error().empty() ? "motion fault" : loop_.error());
      break;
    default:
      break;
  }
}

void Controller::after_move(double now_s) {
  switch (status_.mode) {
    case Mode::calibrating:
      if (calibration_returning_) {
        calibration_returning_ = false;
        start_solve();
        break;
      }
      // Arrived at a pose: with calibration_slack_mm the travel ended with the lower cables
      // already pulled (its cable ramp), so that state is measured first, then the hanging one.
      if (!raw_move_ && cfg_.servo.calibration_slack_mm > 0) calibration_state_ = 2;
      begin_measurement(now_s);
      break;
    case Mode::homing:
    case Mode::verifying:
      begin_measurement(now_s);
      break;
    case Mode::moving:
      if (arrival_target_mm_) {  // a goto: its end point is checked at rest (and corrected)
        if (!homing_) homing_.emplace(cfg_.servo, *arrival_target_mm_, status_.commanded_mm);
        begin_measurement(now_s);
        break;
      }
      [[fallthrough]];
    default:
      status_.mode = Mode::holding;
      finish(true, "");
      break;
  }
}

void Controller::begin_measurement(double now_s) {
  phase_ = Phase::settling;
  settle_until_s_ = now_s + cfg_.servo.settle_s;
  measure_deadline_s_ = settle_until_s_ + cfg_.servo.lost_timeout_s + 0.2 * cfg_.servo.frames_per_measurement;
  measure_sum_.setZero();
  sigma_sum_ = 0;
  measure_count_ = 0;
  last_generation_ = status_.measurement_generation;
  rest_from_s_ = now_s;
  rest_.reset();
}

bool Controller::collect_measurement(const EffectorMeasurement& m, double now_s, Eigen::Vector2d& mean, double& sigma) {
  if (phase_ == Phase::settling && now_s >= settle_until_s_) phase_ = Phase::measuring;
  if (m.generation == last_generation_) return false;
  last_generation_ = m.generation;
  if (!m.found) return false;
  const double frame_sigma = 0.5 * (m.sigma_mm.x() + m.sigma_mm.y());
  // Settle detection: frames taken since the move ended count as soon as they agree within
  // their noise, and only as many as the wanted precision needs.
  if (cfg_.servo.settle_tolerance_sigma > 0 && m.frame_time_s >= rest_from_s_ && rest_.add(m.pose_mm, frame_sigma)) {
    mean = rest_.mean();
    sigma = rest_.sigma();
    if (status_.mode == Mode::calibrating) status_.calibration_timing.frames += rest_.frames();
    return true;
  }
  // The fixed wait (and the fallback when frames keep disagreeing): frames taken after settle_s.
  if (phase_ != Phase::measuring || m.frame_time_s < settle_until_s_) return false;
  measure_sum_ += m.pose_mm;
  sigma_sum_ += frame_sigma;
  ++measure_count_;
  if (measure_count_ < cfg_.servo.frames_per_measurement) return false;
  mean = measure_sum_ / measure_count_;
  if (status_.mode == Mode::calibrating) status_.calibration_timing.frames += measure_count_;
  sigma = sigma_sum_ / measure_count_ / std::sqrt(static_cast<double>(measure_count_));
  return true;
}

void Controller::after_measurement(const Eigen::Vector2d& mean, double sigma, bool found, double now_s) {
  phase_ = Phase::none;
  if (status_.mode == Mode::homing || (status_.mode == Mode::moving && homing_)) {
    homing_measured(mean, sigma, found, now_s);
  } else if (status_.mode == Mode::calibrating) {
    calibration_measured(mean, sigma, found, now_s);
  } else if (status_.mode == Mode::verifying) {
    verification_measured(mean, found, now_s);
  }
}

// Homing, and a goto's end point: measure at rest, move by the error, until within tolerance.
void Controller::homing_measured(const Eigen::Vector2d& mean, double sigma, bool found, double now_s) {
  const bool homing = status_.mode == Mode::homing;
  const std::string what = homing ? "homing" : "goto";
  if (!found) {
    if (homing) {
      enter_fault("homing: the camera did not see the effector");
    } else {  // the move itself went as planned: no fault, but no checked end point either
      status_.mode = Mode::holding;
      homing_.reset();
      finish(false, "goto: arrived, but the camera did not see the effector to check the end point");
    }
    return;
  }
  const HomingState hs = homing_->update(mean, sigma);
  status_.homing.iterations = homing_->iterations();
  for (int i = 0; i < homing_->iterations(); ++i) {
    status_.homing.error_mm[static_cast<std::size_t>(i)] = homing_->iteration(i).error_mm;
  }
  if (hs == HomingState::done) {
    if (homing) status_.homed = true;
    // At rest the robot sits on the target when commanded the last pose: that offset is the
    // model error here, and the best first guess of the path correction.
    const Eigen::Vector2d target = homing_->target_mm();
    status_.correction_mm = status_.commanded_mm - target;
    status_.planned_mm = target;
    servo_.set_correction(status_.correction_mm);
    status_.mode = Mode::holding;
    if (!homing) homing_.reset();
    finish(true, "");
  } else if (hs == HomingState::failed && !homing && homing_->out_of_iterations()) {
    // A goto arrived and was measured; its end point is only not as close as asked: it ends
    // where it is, and says how far off (the errors are in the ack).
    char why[160];
    std::snprintf(why, sizeof why, "goto: the end point is %.3f mm off after %d measurements at rest (tolerance %.3f mm)",
                  homing_->iteration(homing_->iterations() - 1).error_mm, homing_->iterations(),
                  cfg_.servo.homing_tolerance_mm);
    status_.mode = Mode::holding;
    homing_.reset();
    finish(true, why);
  } else if (hs == HomingState::failed) {
    status_.mode = Mode::holding;
    const std::string why(homing_->failure());
    if (!homing) homing_.reset();
    finish(false, what + " failed: " + why);
  } else {
    servo_during_move_ = false;
    if (auto r = start_move(make_line(status_.commanded_mm, homing_->command_mm()), now_s); !r) {
      status_.mode = Mode::holding;
      if (!homing) homing_.reset();
      finish(false, what + ": " + r.error().message);
    }
  }
}

void Controller::calibration_measured(const Eigen::Vector2d& mean, double sigma, bool found, double now_s) {
  ++status_.calibration_timing.measurements;
  calib::CalibrationSample s;
  s.steps = status_.commanded_steps;
  if (found) {
    s.camera_mm = mean;
    s.camera_sigma_mm = Eigen::Vector2d::Constant(std::max(sigma, 1e-3));
  }
  if (calibration_state_ == 1) {
    // Hanging: the upper cables hold the robot, the paid-out lower ones are known slack.
    double mean_y = 0;
    for (const auto& a : model_.robot().anchors_mm) mean_y += a.y() / kCables;
    for (std::size_t i = 0; i < kCables; ++i) {
      s.cable_state[i] = model_.robot().anchors_mm[i].y() > mean_y ? calib::CableState::slack : calib::CableState::taut;
    }
  }
  samples_.push_back(s);
  if (calibration_state_ == 2) {
    // Pulled (or at the model's lengths without a pull): now pay the lower cables out to hang.
    calibration_state_ = 1;
    lower_offset_mm_ = cfg_.servo.calibration_slack_mm;
    if (auto r = start_cable_move(lower_cables_moved(lower_offset_mm_), now_s); !r) {
      status_.mode = Mode::holding;
      finish(false, "calibration: " + r.error().message);
    }
    return;
  }
  calibration_state_ = 0;
  ++status_.calibration_pose;
  const auto next = static_cast<std::size_t>(status_.calibration_pose);
  if (next < calibration_poses_.size()) {
    servo_during_move_ = false;
    ramp_to_mm_ = arrival_offset_mm();  // out of the hanging state on the way
    if (auto r = start_move(make_line(status_.commanded_mm, calibration_poses_[next]), now_s); !r) {
      status_.mode = Mode::holding;
      finish(false, "calibration: " + r.error().message);
    }
    return;
  }
  // Back home before solving: the last pose may sit on the workspace margin, and re-expressed
  // in the new model (or left in a hanging state) it could lie just outside, where no path may
  // start.
  servo_during_move_ = false;
  calibration_returning_ = true;
  ramp_to_mm_ = 0.0;  // home at the model's lengths
  if (auto r = start_move(make_line(status_.commanded_mm, model_.home_mm()), now_s); !r) {
    calibration_returning_ = false;
    start_solve();
  }
}

// A verification pose measured at rest: its landing error as the camera sees it (the model
// commanded the pose, nothing corrected it), then the next pose, or the summary.
void Controller::verification_measured(const Eigen::Vector2d& mean, bool found, double now_s) {
  const auto k = static_cast<std::size_t>(status_.homing.iterations);
  status_.homing.error_mm[k] = found ? (mean - verify_poses_[k]).norm() : -1.0;  // -1: not seen
  status_.homing.iterations = static_cast<int>(k) + 1;
  if (k + 1 < verify_poses_.size()) {
    if (auto r = start_move(make_line(status_.commanded_mm, verify_poses_[k + 1]), now_s); !r) {
      status_.mode = Mode::holding;
      finish(false, "verify: " + r.error().message);
    }
    return;
  }
  double sum2 = 0, max_mm = 0;
  int seen = 0;
  for (std::size_t i = 0; i <= k; ++i) {
    const double e = status_.homing.error_mm[i];
    if (e < 0) continue;
    sum2 += e * e;
    max_mm = std::max(max_mm, e);
    ++seen;
  }
  status_.mode = Mode::holding;
  char why[200];
  if (seen == 0) {
    std::snprintf(why, sizeof why, "verify: the camera did not see the effector at any of the %zu poses", k + 1);
    finish(false, why);
    return;
  }
  std::snprintf(why, sizeof why,
                "verify: landing error at %d of %zu poses, camera-measured: RMS %.3f mm, max %.3f mm", seen, k + 1,
                std::sqrt(sum2 / seen), max_mm);
  finish(true, why);
}

void Controller::start_solve() {
  // Solved off the control thread (the driver's worker): Ceres takes tens of milliseconds.
  phase_ = Phase::solving;
  requests_.solve = SolveRequest{++last_request_id_, model_.robot(), model_.drives(), cfg_.calibration, samples_};
  awaited_id_ = last_request_id_;
}

void Controller::use_model(RobotModel m) {
  model_ = std::move(m);
  // The motors have not moved: re-express where they are in the new model.
  const ForwardResult f = model_.forward(model_.lengths_for_steps(status_.commanded_steps), status_.commanded_mm);
  if (f.converged) status_.commanded_mm = f.pose_mm;
  status_.planned_mm = status_.commanded_mm;
  status_.correction_mm.setZero();
  servo_.set_correction(Eigen::Vector2d::Zero());
}

void Controller::finish(bool ok, std::string reason) {
  status_.finished_id = status_.active_id;
  status_.finished_ok = ok;
  status_.finished_reason = std::move(reason);
  status_.active_id = 0;
}

void Controller::enter_fault(std::string reason) {
  if (status_.mode == Mode::fault) return;
  status_.mode = Mode::fault;
  status_.fault_reason = reason;
  // Whichever path noticed it (the stream or the link check), a vanished port is the cause.
  board_lost_ = link_.snapshot().fault == LinkFault::disconnected;
  reopens_at_loss_ = link_.snapshot().reopens;
  phase_ = Phase::none;
  homing_.reset();
  if (status_.active_id != 0) finish(false, std::move(reason));
}

}  // namespace cdpr::control
