// The lcm thread of the daemon (daemon_impl.hpp): commands in (validated, acknowledged,
// repeated ids answered again), telemetry out, health once a second.
#include <array>
#include <cstdio>

#include <cdpr/calibration_t.hpp>
#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/state_t.hpp>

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
  m.length_at_zero_steps_mm.resize(4);
  for (std::size_t i = 0; i < 4; ++i) {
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
  h.threads.push_back(std::move(t));
}

}  // namespace

// lcm thread
void Daemon::Impl::run_lcm() {
  std::vector<std::uint8_t> scratch;
  RecentCommands recent;
  std::uint64_t malformed = 0;
  auto publish_ack = [&](const AckSample& a) {
    cdpr::command_ack_t m = to_message(a);
    m.instance_id = instance_id;
    if (auto r = publish_message(*bus, "CDPR_COMMAND_ACK", m, scratch); !r) {
      std::fprintf(stderr, "cdpr-servod: LCM publish failed: %s\n", r.error().message.c_str());
    }
  };
  auto on_command = [&](std::string_view, std::span<const std::uint8_t> data) {
    auto msg = io::decode_message<cdpr::command_t>(data);
    if (!msg) {
      // No id to answer to: count it and say so (rate-limited so a flood cannot fill the log).
      if (malformed++ < 10 || malformed % 1000 == 0) {
        std::fprintf(stderr, "cdpr-servod: ignored a malformed CDPR_COMMAND (%s)\n", msg.error().message.c_str());
      }
      return;
    }
    if (RecentCommands::Entry* seen = recent.find(msg->id)) {
      for (const AckSample& a : seen->acks) publish_ack(a);  // a repeat: answer again, do not re-run
      return;
    }
    RecentCommands::Entry& entry = recent.add(msg->id);
    auto cmd = parse_command(msg->id, msg->name, msg->args, msg->text);
    AckSample refusal;
    refusal.id = msg->id;
    refusal.name = msg->name.substr(0, 64);  // untrusted: the ack echoes a bounded name
    refusal.done = true;
    if (!cmd) {
      refusal.reason = cmd.error().message;
    } else if (msg->id <= 0) {
      refusal.reason = "command id must be positive";
    } else if (!commands.try_push(std::move(*cmd))) {
      refusal.reason = "busy: command queue full";
    } else {
      return;  // the control thread acknowledges it
    }
    entry.acks.push_back(refusal);
    publish_ack(refusal);
  };
  if (auto r = bus->subscribe("CDPR_COMMAND", on_command); !r) {
    std::fprintf(stderr, "cdpr-servod: cannot subscribe to CDPR_COMMAND: %s\n", r.error().message.c_str());
  }

  cdpr::state_t state_msg;
  cdpr::landmarks_t landmarks_msg;
  std::int64_t next_health_ns = io::monotonic_now_ns() + 1'000'000'000;
  std::int64_t last_health_ns = io::monotonic_now_ns();
  std::uint64_t last_captured = 0, last_processed = 0;
  StateSample state;
  LandmarksSample lm;
  AckSample ack;
  CalibrationSample cal;
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    (void)bus->handle(0.002);
    const std::int64_t t0 = io::monotonic_now_ns();
    while (acks.try_pop(ack)) {
      if (RecentCommands::Entry* e = recent.find(ack.id)) e->acks.push_back(ack);
      publish_ack(ack);
    }
    while (states.try_pop(state)) {
      fill(state_msg, state, to_string(state.mode));
      state_msg.instance_id = instance_id;
      (void)publish_message(*bus, "CDPR_STATE", state_msg, scratch);
    }
    while (landmarks.try_pop(lm)) {
      fill(landmarks_msg, lm);
      (void)publish_message(*bus, "CDPR_LANDMARKS", landmarks_msg, scratch);
    }
    while (calibrations.try_pop(cal)) (void)publish_message(*bus, "CDPR_CALIBRATION", to_message(cal), scratch);

    if (t0 >= next_health_ns) {
      const double dt = static_cast<double>(t0 - last_health_ns) * 1e-9;
      last_health_ns = t0;
      next_health_ns += 1'000'000'000;
      if (next_health_ns < t0) next_health_ns = t0 + 1'000'000'000;
      cdpr::health_t h;
      h.utime = t0 / 1000;
      h.instance_id = instance_id;
      const std::uint64_t captured = frames_captured.load(), processed = frames_processed.load();
      h.frame_rate_hz = static_cast<double>(captured - last_captured) / dt;
      h.processed_rate_hz = static_cast<double>(processed - last_processed) / dt;
      last_captured = captured;
      last_processed = processed;
      h.frames_captured = static_cast<std::int64_t>(captured);
      h.frames_dropped = static_cast<std::int64_t>(frames->drops());
      h.frames_corrupt = static_cast<std::int64_t>(frames_corrupt.load());
      const ThreadStatsSnapshot lat = latency_stats.take();
      h.latency_mean_s = lat.mean_s;
      h.latency_max_s = lat.max_s;
      add_thread(h, "capture", capture_stats);
      add_thread(h, "vision", vision_stats);
      add_thread(h, "control", control_stats);
      add_thread(h, "link", link_stats);
      add_thread(h, "lcm", lcm_stats);
      h.thread_count = static_cast<std::int32_t>(h.threads.size());
      h.camera_status = camera_status.get();
      h.link_status = link_status.get();
      h.camera_reopens = static_cast<std::int64_t>(camera_reopens.load());
      h.link_reconnects = 0;
      (void)publish_message(*bus, "CDPR_HEALTH", h, scratch);
    }
    lcm_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9);
  }
  // Whatever the control thread said last (the stop at shutdown) still goes out.
  while (acks.try_pop(ack)) publish_ack(ack);
}

}  // namespace cdpr::runtime
