#include "cdpr/control/visual_servo.hpp"

namespace cdpr {

void VisualServo::reset(double now_s) {
  clear_history();
  correction_mm_.setZero();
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
  const Eigen::Vector2d innovation = ideal - correction_mm_;
  const bool consistent = previous_valid_ && (ideal - previous_ideal_mm_).norm() <= cfg_.outlier_gate_mm;
  previous_ideal_mm_ = ideal;
  previous_valid_ = true;
  if (innovation.norm() > cfg_.outlier_gate_mm && !consistent) {
    ++stats_.outliers;
    return ServoVerdict::outlier;
  }
  correction_mm_ += cfg_.path_gain * innovation;
  const double n = correction_mm_.norm();
  saturated_ = n > cfg_.max_correction_mm;
  if (saturated_) correction_mm_ *= cfg_.max_correction_mm / n;
  stats_.last_error_mm = (then.planned_mm - measured_mm).norm();
  ++stats_.applied;
  last_good_s_ = now_s;
  return ServoVerdict::applied;
}

}  // namespace cdpr
