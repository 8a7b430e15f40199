#include "cdpr/control/motion_loop.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::control {

const char* to_string(MotionLoopState s) {
  switch (s) {
    case MotionLoopState::idle: return "idle";
    case MotionLoopState::streaming: return "streaming";
    case MotionLoopState::finishing: return "finishing";
    case MotionLoopState::stopping: return "stopping";
    case MotionLoopState::done: return "done";
    case MotionLoopState::stopped: return "stopped";
    case MotionLoopState::fault: return "fault";
  }
  return "?";
}

MotionLoop::MotionLoop(MotionLink& link, const ControlConfig& control) : link_(link), control_(control) {}

Result<void> MotionLoop::start(std::span<const CableSegment> segments) {
  if (state_ == MotionLoopState::streaming || state_ == MotionLoopState::finishing ||
      state_ == MotionLoopState::stopping) {
    return fail("motion loop: a run is in progress");
  }
  if (state_ == MotionLoopState::fault || link_.snapshot().fault != LinkFault::none) {
    return fail("motion loop: fault latched (" + link_.snapshot().fault_reason + "); clear it first");
  }
  segments_ = segments;
  track_ = MotionTrack{};
  track_.execution_lag_s = lag_s_;
  track_.segments_total = segments.size();
  track_.reported_valid = link_.snapshot().position_valid;
  track_.reported_axis_mm = link_.snapshot().reported_axis_mm;
  track_.planned_axis_mm = track_.reported_axis_mm;
  track_.commanded_axis_mm = track_.reported_axis_mm;
  start_axis_mm_ = track_.reported_axis_mm;
  error_.clear();
  start_s_ = -1;
  wait_queued_ = false;
  stop_req_ = false;
  state_ = MotionLoopState::streaming;
  return {};
}

void MotionLoop::feed(double now_s) {
  const std::size_t cap = static_cast<std::size_t>(std::max(control_.max_queued_lines, 1));
  const double elapsed_s = now_s - start_s_;
  while (track_.segments_queued < segments_.size() && link_.queue_space() > 0 &&
         link_.snapshot().lines_pending < cap) {
    const CableSegment& s = segments_[track_.segments_queued];
    // Paced streaming: a line goes out no earlier than stream_lead_s before its planned start,
    // so the board runs at most that far behind the plan (its planner would otherwise take
    // seconds of motion, and a visual correction would wait that long to take effect).
    if (control_.stream_lead_s > 0 && s.end_time_s - s.duration_s > elapsed_s + control_.stream_lead_s) break;
    if (auto r = link_.queue_move(s.axis_mm, s.feed_mm_min); !r) {
      if (link_.snapshot().fault != LinkFault::none) return;  // tick() reports the fault
      state_ = MotionLoopState::fault;
      error_ = r.error().message;
      return;
    }
    ++track_.segments_queued;
    track_.commanded_axis_mm = s.axis_mm;
  }
  if (track_.segments_queued == segments_.size() && !wait_queued_ && link_.queue_space() > 0) {
    // G4 P0: its acknowledgement means the board's planner has run empty.
    if (link_.queue_wait_idle()) wait_queued_ = true;
  }
}

void MotionLoop::update_track(double now_s) {
  const LinkSnapshot& snap = link_.snapshot();
  track_.elapsed_s = start_s_ < 0 ? 0.0 : now_s - start_s_;
  track_.reported_valid = snap.position_valid;
  track_.reported_axis_mm = snap.reported_axis_mm;
  if (!segments_.empty()) {
    // Planned position: linear in each segment between its planned start and end times.
    const double t = track_.elapsed_s;
    std::size_t k = 0;
    while (k < segments_.size() && segments_[k].end_time_s < t) ++k;
    if (k >= segments_.size()) {
      track_.planned_axis_mm = segments_.back().axis_mm;
    } else {
      const CableSegment& s = segments_[k];
      const double t0 = s.end_time_s - s.duration_s;
      const double f = s.duration_s > 0 ? std::clamp((t - t0) / s.duration_s, 0.0, 1.0) : 1.0;
      for (int i = 0; i < kCables; ++i) {
        const auto j = static_cast<std::size_t>(i);
        const double a = k > 0 ? segments_[k - 1].axis_mm[j] : start_axis_mm_[j];
        track_.planned_axis_mm[j] = a + (s.axis_mm[j] - a) * f;
      }
    }
    if (snap.position_valid && snap.stats.status_reports != lag_status_seen_) {
      lag_status_seen_ = snap.stats.status_reports;
      if (state_ == MotionLoopState::streaming || state_ == MotionLoopState::finishing) update_lag(t, k);
    }
    if (snap.position_valid && state_ == MotionLoopState::streaming) {
      for (int i = 0; i < kCables; ++i) {
        track_.max_lag_mm = std::max(track_.max_lag_mm,
                                     std::abs(track_.planned_axis_mm[static_cast<std::size_t>(i)] -
                                              track_.reported_axis_mm[static_cast<std::size_t>(i)]));
      }
    }
  }
}

void MotionLoop::update_lag(double elapsed_s, std::size_t segment) {
  // The planned time whose axis position is closest to the reported one (axis space: motor
  // positions, exact, unlike any camera-side estimate that mixes timing with model error).
  constexpr double kMaxLag_s = 3.0;
  const std::array<double, kCables>& r = track_.reported_axis_mm;
  const double report_time_s = elapsed_s - link_.snapshot().reported_age_s;
  double best = INFINITY, tau = -1;
  const std::size_t last = std::min(segment, segments_.size() - 1);
  for (std::size_t j = last + 1; j-- > 0;) {
    const CableSegment& sg = segments_[j];
    const double t0 = sg.end_time_s - sg.duration_s;
    if (t0 < report_time_s - kMaxLag_s) break;
    const std::array<double, kCables>& a = j > 0 ? segments_[j - 1].axis_mm : start_axis_mm_;
    double len2 = 0, dot = 0;
    for (std::size_t i = 0; i < kCables; ++i) {
      len2 += (sg.axis_mm[i] - a[i]) * (sg.axis_mm[i] - a[i]);
      dot += (r[i] - a[i]) * (sg.axis_mm[i] - a[i]);
    }
    if (len2 <= 0) continue;
    const double w = std::clamp(dot / len2, 0.0, 1.0);
    double d2 = 0;
    for (std::size_t i = 0; i < kCables; ++i) {
      const double q = a[i] + w * (sg.axis_mm[i] - a[i]);
      d2 += (q - r[i]) * (q - r[i]);
    }
    if (d2 < best) {
      best = d2;
      tau = t0 + w * sg.duration_s;
    }
  }
  // Only while the board is on its way (at the very start or after the end, the closest point
  // is an end of the path and says nothing about timing).
  if (tau <= 0 || tau >= segments_.back().end_time_s) return;
  const double sample = std::clamp(report_time_s - tau, 0.0, kMaxLag_s);
  lag_s_ = lag_valid_ ? lag_s_ + 0.2 * (sample - lag_s_) : sample;
  lag_valid_ = true;
  track_.execution_lag_s = lag_s_;
}

void MotionLoop::tick(double now_s) {
  link_.poll();
  if (estop_req_.exchange(false)) {
    link_.emergency_stop();
    state_ = MotionLoopState::fault;
    error_ = link_.snapshot().fault_reason;
  }
  if (clear_req_.exchange(false) && !clearing_) {
    clearing_ = true;
    link_.begin_clear_fault();
  }
  if (clearing_) {
    // The clear runs in the link (its reset, the board's welcome, the unlock): its outcome comes
    // on a later tick, or on this one from a link whose clear does not wait.
    if (auto r = link_.take_clear_outcome()) {
      clearing_ = false;
      ++clears_ended_;
      if (*r) {
        if (state_ == MotionLoopState::fault) state_ = MotionLoopState::idle;
        error_.clear();
      } else {
        error_ = r->error().message;
      }
    }
  }
  const LinkSnapshot& snap = link_.snapshot();
  if (snap.fault != LinkFault::none && state_ != MotionLoopState::fault) {
    state_ = MotionLoopState::fault;
    error_ = snap.fault_reason;
  }
  if (stop_req_.exchange(false) &&
      (state_ == MotionLoopState::streaming || state_ == MotionLoopState::finishing)) {
    link_.stop();
    state_ = MotionLoopState::stopping;
  }
  switch (state_) {
    case MotionLoopState::streaming:
    case MotionLoopState::finishing:
      if (start_s_ < 0) start_s_ = now_s;
      feed(now_s);
      if (state_ == MotionLoopState::streaming && wait_queued_) {
        state_ = MotionLoopState::finishing;
        status_at_drain_ = UINT64_MAX;
      }
      if (state_ == MotionLoopState::finishing && link_.drained()) {
        // One status report generated after the G4 P0 acknowledgement gives the final position.
        if (status_at_drain_ == UINT64_MAX) status_at_drain_ = snap.stats.status_reports;
        if (snap.stats.status_reports > status_at_drain_) state_ = MotionLoopState::done;
      }
      break;
    case MotionLoopState::stopping:
      if (snap.state == LinkState::idle) state_ = MotionLoopState::stopped;
      break;
    default:
      break;
  }
  update_track(now_s);
}

}  // namespace cdpr::control
