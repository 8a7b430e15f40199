#include "cdpr/control/visual_servo.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::control {

void VisualServo::reset(double now_s) {
  clear_history();
  correction_mm_.setZero();
  estimate_mm_.setZero();
  last_record_s_ = now_s;
  saturated_ = false;
  last_good_s_ = now_s;
  stats_ = {};
}

void VisualServo::clear_history() {
  head_ = 0;
  count_ = 0;
  previous_valid_ = false;
}

void VisualServo::record(double t_s, const Eigen::Vector2d& planned_mm, const Eigen::Vector2d& commanded_mm) {
  // The applied correction follows the estimate through a first-order low-pass (and never
  // faster than a rate cap): a correction that changes abruptly between two short G1 segments
  // is a corner in cable space, which grbl's junction-deviation limit slows down for, and the
  // board would fall behind the plan.
  const double dt = std::clamp(t_s - last_record_s_, 0.0, 0.1);
  last_record_s_ = t_s;
  Eigen::Vector2d step = (estimate_mm_ - correction_mm_) * (1.0 - std::exp(-dt / kCorrectionTimeConstant_s));
  const double max_step = kMaxCorrectionRate_mm_s * dt;
  if (step.norm() > max_step) step *= max_step / step.norm();
  correction_mm_ += step;
  history_[static_cast<std::size_t>(head_)] = Entry{t_s, planned_mm, commanded_mm};
  head_ = (head_ + 1) % kHistory;
  if (count_ < kHistory) ++count_;
}

bool VisualServo::lookup(double t_s, Entry& out) const {
  if (count_ == 0) return false;
  auto at = [&](int k) -> const Entry& {  // k = 0 is the oldest entry
    const int idx = (head_ - count_ + k + kHistory) % kHistory;
    return history_[static_cast<std::size_t>(idx)];
  };
  if (t_s < at(0).t_s) return false;  // older than anything we remember
  const Entry& newest = at(count_ - 1);
  if (t_s >= newest.t_s) {
    out = newest;
    return true;
  }
  // Binary search for the pair around t_s, then interpolate linearly.
  int lo = 0, hi = count_ - 1;
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    if (at(mid).t_s <= t_s) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const Entry& a = at(lo);
  const Entry& b = at(hi);
  const double span = b.t_s - a.t_s;
  const double w = span > 0 ? (t_s - a.t_s) / span : 0.0;
  out.t_s = t_s;
  out.planned_mm = a.planned_mm + w * (b.planned_mm - a.planned_mm);
  out.commanded_mm = a.commanded_mm + w * (b.commanded_mm - a.commanded_mm);
  return true;
}

ServoVerdict VisualServo::on_measurement(double frame_time_s, const Eigen::Vector2d& measured_mm, double now_s) {
  stats_.last_age_s = now_s - frame_time_s;
  Entry then{};
  if (count_ == 0) return ServoVerdict::no_history;
  if (!lookup(frame_time_s, then) || !measured_mm.allFinite()) {
    ++stats_.too_old;
    return ServoVerdict::too_old;
  }
  // The robot went to commanded + bias, so the correction that would have put it on the plan is
  // -bias = commanded_then - measured (whatever correction was active then).
  const Eigen::Vector2d ideal = then.commanded_mm - measured_mm;
  Eigen::Vector2d innovation = ideal - estimate_mm_;
  // Along the path, a bias and a timing error look the same (10 ms of execution lag is 1 mm at
  // 100 mm/s), and a timing error learned as bias turns into a path error at the next corner.
  // So while moving, the along-path part is learned kAlongPathWeight (0) as fast as the part
  // across the path; at rest, all of it.
  // Moving: the plan moved within the last kDirectionWindow_s, or moved at all within the last
  // kSettleWindow_s (at a corner or the end the plan stops first and the robot, behind it,
  // still arrives: what it shows then is timing, along the last direction).
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();
  Entry before{};
  if (lookup(frame_time_s - kDirectionWindow_s, before)) {
    const Eigen::Vector2d d = then.planned_mm - before.planned_mm;
    if (d.norm() > kRestSpeed_mm_s * kDirectionWindow_s) direction = d;
  }
  if (direction.isZero() && lookup(frame_time_s - kSettleWindow_s, before)) {
    const Eigen::Vector2d d = then.planned_mm - before.planned_mm;
    if (d.norm() > kRestSpeed_mm_s * kDirectionWindow_s) direction = d;
  }
  if (!direction.isZero()) {
    const Eigen::Vector2d t = direction.normalized();
    innovation += (kAlongPathWeight - 1.0) * t.dot(innovation) * t;
  }
  const bool consistent = previous_valid_ && (ideal - previous_ideal_mm_).norm() <= cfg_.outlier_gate_mm;
  previous_ideal_mm_ = ideal;
  previous_valid_ = true;
  if (innovation.norm() > cfg_.outlier_gate_mm && !consistent) {
    ++stats_.outliers;
    return ServoVerdict::outlier;
  }
  estimate_mm_ += cfg_.path_gain * innovation;
  const double n = estimate_mm_.norm();
  saturated_ = n > cfg_.max_correction_mm;
  if (saturated_) estimate_mm_ *= cfg_.max_correction_mm / n;
  stats_.last_error_mm = (then.planned_mm - measured_mm).norm();
  ++stats_.applied;
  last_good_s_ = now_s;
  return ServoVerdict::applied;
}

}  // namespace cdpr::control
