// The telemetry (lcm) thread of the daemon (daemon_impl.hpp): commands in (validated,
// acknowledged, repeated ids answered again), telemetry out, health once a second; the camera
// status made text. Channel names: io/lcm_channels.hpp.
#include <array>
#include <cstdio>
#include <optional>

#include <cdpr/calibration_t.hpp>
#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/drift_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/sim_truth_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_channels.hpp"
#include "cdpr/runtime/drift_stage.hpp"
#include "cdpr/runtime/scan_worker.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

std::int64_t now_us() { return io::monotonic_now_ns() / 1000; }

/// The acknowledgements of the last commands, so a sender that repeats a command (its first
/// ack was lost) gets the same answers instead of a second execution.
class RecentCommands {
 public:
  struct Entry {
    std::int64_t id = 0;
    std::vector<AckSample> acks;
  };
  Entry* find(std::int64_t id) {
    for (Entry& e : entries_) {
      if (e.id == id && id != 0) return &e;
    }
    return nullptr;
  }
  Entry& add(std::int64_t id) {
    Entry& e = entries_[next_++ % entries_.size()];
    e.id = id;
    e.acks.clear();
    return e;
  }

 private:
  std::array<Entry, 64> entries_{};
  std::size_t next_ = 0;
};

void fill(cdpr::state_t& m, const StateSample& s, const std::string& mode_name) {
  m.utime = s.utime;
  m.sequence = s.sequence;
  m.mode = mode_name;
  m.fault = s.fault.data();
  m.active_command_id = s.active_id;
  m.homed = s.homed;
  m.calibration_generation = static_cast<std::int64_t>(s.calibration_generation);
  m.commanded = {s.commanded_mm.x(), s.commanded_mm.y()};
  m.planned = {s.planned_mm.x(), s.planned_mm.y()};
  m.measured = {s.measured_mm.x(), s.measured_mm.y()};
  m.measured_valid = s.measured_valid;
  m.measured_sigma_mm[0] = s.measured_sigma_mm.x();
  m.measured_sigma_mm[1] = s.measured_sigma_mm.y();
  m.measurement_age_s = s.measurement_age_s;
  m.correction = {s.correction_mm.x(), s.correction_mm.y()};
  m.cable_count = 4;
  m.cable_length_mm.assign(s.cable_length_mm.begin(), s.cable_length_mm.end());
  m.target_steps.assign(s.target_steps.begin(), s.target_steps.end());
  m.reported_steps.assign(s.reported_steps.begin(), s.reported_steps.end());
  m.reported_valid = s.reported_valid;
  m.board = {s.board_mm.x(), s.board_mm.y()};
  m.board_valid = s.board_valid;
  m.loop_time_s = s.loop_time_s;
}

void fill(cdpr::landmarks_t& m, const LandmarksSample& s) {
  m.utime = s.utime;
  m.frame_utime = s.frame_utime;
  m.frame_sequence = s.frame_sequence;
  m.mode = s.mode.data();
  m.vision_time_s = s.vision_time_s;
  m.count = s.count;
  m.landmarks.resize(static_cast<std::size_t>(s.count));
  for (std::size_t i = 0; i < m.landmarks.size(); ++i) {
    const LandmarksSample::Landmark& l = s.landmarks[i];
    cdpr::landmark_t& o = m.landmarks[i];
    o.name = l.name.data();
    o.size_mm = l.size_mm;
    o.center_px[0] = l.center_px[0];
    o.center_px[1] = l.center_px[1];
    for (int k = 0; k < 4; ++k) {
      o.corners_px[k][0] = l.corners_px[static_cast<std::size_t>(k)][0];
      o.corners_px[k][1] = l.corners_px[static_cast<std::size_t>(k)][1];
    }
  }
  m.effector_valid = s.effector_valid;
  m.effector = {s.effector_mm.x(), s.effector_mm.y()};
  m.effector_sigma_mm[0] = s.effector_sigma_mm.x();
  m.effector_sigma_mm[1] = s.effector_sigma_mm.y();
  m.effector_center_px[0] = s.effector_center_px[0];
  m.effector_center_px[1] = s.effector_center_px[1];
}

cdpr::command_ack_t to_message(const AckSample& a) {
  cdpr::command_ack_t m;
  m.utime = now_us();
  m.id = a.id;
  m.name = a.name;
  m.accepted = a.accepted;
  m.done = a.done;
  m.succeeded = a.succeeded;
  m.reason = a.reason;
  m.error_count = static_cast<std::int32_t>(a.error_mm.size());
  m.error_mm = a.error_mm;
  return m;
}

cdpr::calibration_t to_message(const CalibrationSample& c) {
  cdpr::calibration_t m;
  m.utime = now_us();
  m.source = c.source;
  m.applied = c.applied;
  m.reason = c.reason;
  m.cable_count = 4;
  m.anchors.resize(4);
  m.anchor_sigma_mm.assign(4, std::vector<double>(2, 0.0));
  m.effective_diameter_mm.resize(4);
  m.effective_diameter_sigma_mm.assign(4, 0.0);
  m.length_at_zero_steps_mm.resize(kCables);
  for (std::size_t i = 0; i < kCables; ++i) {
    m.anchors[i] = {c.robot.anchors_mm[i].x(), c.robot.anchors_mm[i].y()};
    m.effective_diameter_mm[i] = c.drives.effective_diameter_mm ? (*c.drives.effective_diameter_mm)[i] : 0.0;
    m.length_at_zero_steps_mm[i] = c.length_at_zero_steps_mm[i];
    if (c.sigma) {
      m.anchor_sigma_mm[i] = {c.sigma->anchors_mm[i].x(), c.sigma->anchors_mm[i].y()};
      m.effective_diameter_sigma_mm[i] = c.sigma->effective_diameter_mm[i];
    }
  }
  m.residual_rms_mm = c.residual_rms_mm;
  m.samples_used = c.samples_used;
  m.samples_rejected = c.samples_rejected;
  return m;
}

void add_thread(cdpr::health_t& h, const char* name, ThreadStats& stats) {
  const ThreadStatsSnapshot s = stats.take();
  cdpr::thread_health_t t;
  t.name = name;
  t.loop_mean_s = s.mean_s;
  t.loop_max_s = s.max_s;
  t.period_s = s.period_s;
  t.loops = static_cast<std::int64_t>(s.loops);
  t.overruns = static_cast<std::int64_t>(s.overruns);
  t.overruns_total = static_cast<std::int64_t>(s.overruns_total);
  t.loop_max_total_s = s.max_total_s;
  h.threads.push_back(std::move(t));
}

void fill_latency(cdpr::health_t& h, const LatencyBreakdown::Period& p) {
  h.latency_frames = static_cast<std::int32_t>(p.frames);
  for (std::size_t i = 0; i < LatencyBreakdown::kStages; ++i) {
    h.latency_p50_ms[i] = p.stages[i].p50_ms;
    h.latency_p99_ms[i] = p.stages[i].p99_ms;
    h.latency_max_ms[i] = p.stages[i].max_ms;
  }
  h.daemon_latency_p50_ms = p.daemon.p50_ms;
  h.daemon_latency_p99_ms = p.daemon.p99_ms;
  h.daemon_latency_max_ms = p.daemon.max_ms;
  h.source_p50_ms = p.source.p50_ms;
  h.source_p99_ms = p.source.p99_ms;
  h.source_max_ms = p.source.max_ms;
}

/// The lcm thread's work: commands in, telemetry out, health once a second. The only place the
/// camera status becomes text.
class Telemetry {
 public:
  explicit Telemetry(Daemon::Impl& d) : d_(d), p_(*d.pipe) {}

  void subscribe() {
    auto handler = [this](std::string_view, std::span<const std::uint8_t> data) { on_command(data); };
    if (auto r = d_.bus->subscribe(io::kCommandChannel, handler); !r) {
      std::fprintf(stderr, "cdpr-servod: cannot subscribe to %s: %s\n", io::kCommandChannel, r.error().message.c_str());
    }
  }

  void loop_once() {
    (void)d_.bus->handle(0.001);  // a state message waits for this at most: part of the latency
    const std::int64_t t0 = io::monotonic_now_ns();
    drain_queues();
    update_camera_text();
    if (t0 >= next_health_ns_) publish_health(t0);
    d_.lcm_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9);
  }

  /// Whatever the control thread said last (the stop at shutdown) still goes out.
  void flush_acks() {
    while (p_.acks.try_pop(ack_)) publish_ack(ack_);
  }

 private:
  void publish_ack(const AckSample& a) {
    cdpr::command_ack_t m = to_message(a);
    m.instance_id = d_.instance_id;
    if (auto r = publish_message(*d_.bus, io::kCommandAckChannel, m, scratch_); !r) {
      std::fprintf(stderr, "cdpr-servod: LCM publish failed: %s\n", r.error().message.c_str());
    }
  }

  void on_command(std::span<const std::uint8_t> data) {
    auto msg = io::decode_message<cdpr::command_t>(data);
    if (!msg) {
      // No id to answer to: count it and say so (rate-limited so a flood cannot fill the log).
      if (malformed_++ < 10 || malformed_ % 1000 == 0) {
        std::fprintf(stderr, "cdpr-servod: ignored a malformed %s (%s)\n", io::kCommandChannel, msg.error().message.c_str());
      }
      return;
    }
    if (RecentCommands::Entry* seen = recent_.find(msg->id)) {
      for (const AckSample& a : seen->acks) publish_ack(a);  // a repeat: answer again, do not re-run
      return;
    }
    RecentCommands::Entry& entry = recent_.add(msg->id);
    auto cmd = control::parse_command(msg->id, msg->name, msg->args, msg->text);
    if (cmd) {
      control::load_path_points(*cmd);  // the files are read here, not on the control thread
      load_scan_plan(*cmd);
    }
    AckSample refusal;
    refusal.id = msg->id;
    refusal.name = msg->name.substr(0, 64);  // untrusted: the ack echoes a bounded name
    refusal.done = true;
    if (!cmd) {
      refusal.reason = cmd.error().message;
    } else if (msg->id <= 0) {
      refusal.reason = "command id must be positive";
    } else if (!p_.commands.try_push(std::move(*cmd))) {
      refusal.reason = "busy: command queue full";
    } else {
      return;  // the control thread acknowledges it
    }
    entry.acks.push_back(refusal);
    publish_ack(refusal);
  }

  void drain_queues() {
    while (p_.acks.try_pop(ack_)) {
      if (RecentCommands::Entry* e = recent_.find(ack_.id)) e->acks.push_back(ack_);
      publish_ack(ack_);
    }
    while (p_.frame_times.try_pop(times_)) latency_.add_frame(times_);  // before the states that use them
    while (p_.states.try_pop(state_)) {
      fill(state_msg_, state_, to_string(state_.mode));
      state_msg_.instance_id = d_.instance_id;
      (void)publish_message(*d_.bus, io::kStateChannel, state_msg_, scratch_);
      if (state_.frame_generation != published_generation_) {
        published_generation_ = state_.frame_generation;
        latency_.state_published(state_.frame_generation, state_.frame_used_ns, io::monotonic_now_ns());
      }
      publish_sim_truth();
      drift_.on_state(state_, static_cast<double>(state_.utime) * 1e-6);
      offer_self_calibration();
      publish_drift();
    }
    while (p_.landmarks.try_pop(lm_)) {
      fill(landmarks_msg_, lm_);
      (void)publish_message(*d_.bus, io::kLandmarksChannel, landmarks_msg_, scratch_);
    }
    while (p_.calibrations.try_pop(cal_)) {
      // Off the control thread: where a calibration in the loop spent its time, in the log.
      if (cal_.timing) std::fprintf(stderr, "cdpr-servod: calibration took %s\n", control::describe(*cal_.timing).c_str());
      cdpr::calibration_t m = to_message(cal_);
      (void)publish_message(*d_.bus, io::kCalibrationChannel, m, scratch_);
      if (m.applied) applied_cal_ = std::move(m);
      if (cal_.applied) watch_drift_of(cal_);
    }
  }

  /// A calibration applied (or loaded at start) is what the drift monitor watches; the nominal
  /// geometry is not: before a calibration the model error is the calibration's job.
  void watch_drift_of(const CalibrationSample& c) {
    if (c.source == "nominal") return;
    sigma_ = c.sigma;
    offered_ = false;
    DrivesConfig drives = c.drives;
    drives.length_at_zero_steps_mm = c.length_at_zero_steps_mm;
    auto model = RobotModel::create(c.robot, drives);
    if (model) drift_.on_calibration(*model, c.source);
  }

  /// CDPR_DRIFT with every observation and start-over of the drift monitor (at most 2 Hz).
  void publish_drift() {
    if (drift_.generation() == published_drift_) return;
    published_drift_ = drift_.generation();
    fill_drift_message(drift_, io::monotonic_now_ns() / 1000, drift_msg_);
    drift_msg_.instance_id = d_.instance_id;
    (void)publish_message(*d_.bus, io::kDriftChannel, drift_msg_, scratch_);
  }

  /// calibration.self_calibration apply: a usable self-calibration goes to the control thread
  /// once; it comes back as an applied calibration, and the monitor starts over from it.
  void offer_self_calibration() {
    if (offered_ || d_.cfg.calibration.self_calibration != "apply") return;
    const auto& sc = drift_.self_calibration();
    if (!sc || !sc->usable) return;
    offered_ = p_.self_calibrations.try_push(calib::as_geometry_calibration(*sc, sigma_));
  }

  /// On the simulator, where the robot really is, beside every state (read now, so the client
  /// can place it in time against the frames: the judge of a path's true error).
  void publish_sim_truth() {
    if (!d_.sim_board || !d_.sim_robot) return;
    const std::int64_t t_us = io::monotonic_now_ns() / 1000;
    const Eigen::Vector2d p = sim_true_pose(d_);
    truth_msg_.utime = t_us;
    truth_msg_.instance_id = d_.instance_id;
    truth_msg_.pose = {p.x(), p.y()};
    (void)publish_message(*d_.bus, io::kSimTruthChannel, truth_msg_, scratch_);
  }

  void update_camera_text() {
    const auto snap = p_.camera.read();
    if (snap.generation == camera_generation_) return;
    camera_generation_ = snap.generation;
    camera_ = *snap.value;
    d_.camera_text.set(io::to_string(camera_));
  }

  void publish_health(std::int64_t t0) {
    const double dt = static_cast<double>(t0 - last_health_ns_) * 1e-9;
    last_health_ns_ = t0;
    next_health_ns_ += 1'000'000'000;
    if (next_health_ns_ < t0) next_health_ns_ = t0 + 1'000'000'000;
    cdpr::health_t h;
    h.utime = t0 / 1000;
    h.instance_id = d_.instance_id;
    const std::uint64_t captured = p_.frames_captured.load(), processed = p_.frames_processed.load();
    h.frame_rate_hz = static_cast<double>(captured - last_captured_) / dt;
    h.processed_rate_hz = static_cast<double>(processed - last_processed_) / dt;
    last_captured_ = captured;
    last_processed_ = processed;
    h.frames_captured = static_cast<std::int64_t>(captured);
    h.frames_dropped = static_cast<std::int64_t>(p_.frames.drops());
    h.frames_corrupt = static_cast<std::int64_t>(p_.frames_corrupt.load());
    const ThreadStatsSnapshot lat = p_.latency_stats.take();
    h.latency_mean_s = lat.mean_s;
    h.latency_max_s = lat.max_s;
    add_thread(h, "capture", p_.capture_stats);
    add_thread(h, "vision", p_.vision_stats);
    add_thread(h, "control", p_.control_stats);
    add_thread(h, "link", d_.link_stats);
    add_thread(h, "lcm", d_.lcm_stats);
    h.thread_count = static_cast<std::int32_t>(h.threads.size());
    h.camera_status = d_.camera_text.get();
    h.link_status = d_.link_status.get();
    h.drift_status = drift_.status();
    h.camera_reopens = static_cast<std::int64_t>(camera_.reopens);
    h.frames_lost = static_cast<std::int64_t>(camera_.frames_lost);
    h.link_reconnects = static_cast<std::int64_t>(d_.link_reopens.load(std::memory_order_relaxed));
    fill_latency(h, latency_.take());
    h.frames_partial = static_cast<std::int64_t>(p_.frames_partial.load());
    (void)publish_message(*d_.bus, io::kHealthChannel, h, scratch_);
    // The geometry in use, again with every health message: a client started later hears it.
    if (applied_cal_) (void)publish_message(*d_.bus, io::kCalibrationChannel, *applied_cal_, scratch_);
  }

  Daemon::Impl& d_;
  Pipeline& p_;
  std::vector<std::uint8_t> scratch_;
  RecentCommands recent_;
  std::uint64_t malformed_ = 0;
  cdpr::state_t state_msg_;
  cdpr::landmarks_t landmarks_msg_;
  cdpr::sim_truth_t truth_msg_;
  std::int64_t next_health_ns_ = io::monotonic_now_ns() + 1'000'000'000;
  std::int64_t last_health_ns_ = io::monotonic_now_ns();
  std::uint64_t last_captured_ = 0, last_processed_ = 0;
  std::uint64_t camera_generation_ = 0;
  io::SourceStatus camera_;
  StateSample state_;
  FrameTimes times_;
  LatencyBreakdown latency_;
  std::uint64_t published_generation_ = 0;
  LandmarksSample lm_;
  AckSample ack_;
  CalibrationSample cal_;
  DriftStage drift_;
  cdpr::drift_t drift_msg_;
  std::uint64_t published_drift_ = 0;
  std::optional<calib::GeometrySigma> sigma_;  ///< of the calibration the monitor watches
  bool offered_ = false;                       ///< its self-calibration went to the control thread
  std::optional<cdpr::calibration_t> applied_cal_;
};

}  // namespace

// lcm thread
void Daemon::Impl::run_telemetry() {
  name_this_thread("cdpr-lcm");
  Telemetry t(*this);
  t.subscribe();
  while (!stop_pipeline.load(std::memory_order_relaxed)) t.loop_once();
  t.flush_acks();
}

}  // namespace cdpr::runtime
