#include "cdpr/sim/grbl_sim_motion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cdpr::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

SimMotion::SimMotion(std::size_t planner_blocks)
    : blocks_(std::max<std::size_t>(planner_blocks, 2)), entry_max_(std::max<std::size_t>(planner_blocks, 2) + 1) {}

SimAxes SimMotion::position_mm() const {
  SimAxes p{};
  for (int i = 0; i < limits_.axes; ++i) p[i] = static_cast<double>(pos_steps_[i]) / limits_.steps_per_mm[i];
  return p;
}

bool SimMotion::add_block(const SimAxes& target_mm, double feed_mm_min) {
  if (planner_full()) return false;
  if (count_ == 0) planned_end_ = pos_steps_;
  Block b;
  b.start = planned_end_;
  double len_linear = 0, len_all = 0;
  for (int i = 0; i < limits_.axes; ++i) {
    b.target[i] = std::llround(target_mm[i] * limits_.steps_per_mm[i]);  // firmware: whole steps
    b.delta_mm[i] = static_cast<double>(b.target[i] - b.start[i]) / limits_.steps_per_mm[i];
    len_all += b.delta_mm[i] * b.delta_mm[i];
    if ((limits_.rotary_mask & (1u << i)) == 0) len_linear += b.delta_mm[i] * b.delta_mm[i];
  }
  if (len_all == 0) return true;  // zero-length blocks are dropped, as grbl does
  b.length = len_linear > 0 ? std::sqrt(len_linear) : std::sqrt(len_all);
  b.nominal = feed_mm_min > 0 ? feed_mm_min / 60.0 : kInf;
  b.accel = kInf;
  for (int i = 0; i < limits_.axes; ++i) {
    b.unit[i] = b.delta_mm[i] / b.length;
    const double u = std::abs(b.unit[i]);
    if (u > 0) {
      b.nominal = std::min(b.nominal, limits_.max_rate_mm_s[i] / u);
      b.accel = std::min(b.accel, limits_.accel_mm_s2[i] / u);
    }
  }
  b.junction = 0;
  if (count_ > 0) {
    const Block& p = at(count_ - 1);
    double dot = 0, np = 0, nc = 0;
    for (int i = 0; i < limits_.axes; ++i) {
      dot += p.delta_mm[i] * b.delta_mm[i];
      np += p.delta_mm[i] * p.delta_mm[i];
      nc += b.delta_mm[i] * b.delta_mm[i];
    }
    const double cos_theta = -dot / std::sqrt(np * nc);
    double vj = 0;
    if (cos_theta < -0.999999) {
      vj = kInf;  // straight on
    } else if (cos_theta < 0.999999) {
      const double sin_half = std::sqrt(0.5 * (1.0 - cos_theta));
      vj = std::sqrt(std::min(p.accel, b.accel) * limits_.junction_deviation_mm * sin_half / (1.0 - sin_half));
    }
    b.junction = std::min({vj, b.nominal, p.nominal});
  }
  at(count_) = b;
  ++count_;
  planned_end_ = b.target;
  return true;
}

void SimMotion::replan() {
  double next_entry = 0;  // the last block ends at rest
  for (std::size_t k = count_; k-- > 1;) {
    const Block& b = at(k);
    next_entry = std::min(b.junction, std::sqrt(next_entry * next_entry + 2.0 * b.accel * b.length));
    entry_max_[k] = next_entry;
  }
}

void SimMotion::finish_front() {
  pos_steps_ = at(0).target;
  head_ = (head_ + 1) % blocks_.size();
  --count_;
}

void SimMotion::step(double dt_s) {
  if (count_ == 0 || dt_s <= 0) {
    speed_ = 0;
    last_vel_ = {};
    return;
  }
  replan();
  Block& b = at(0);
  const double exit = count_ > 1 ? entry_max_[1] : 0.0;
  const double d = b.length - s_;
  double v_allow = hold_ ? 0.0 : std::min(b.nominal, std::sqrt(exit * exit + 2.0 * b.accel * std::max(d, 0.0)));
  // Without a hold, never crawl: the last micrometre is covered at the speed that stops on it.
  if (!hold_) v_allow = std::max(v_allow, std::min(b.nominal, std::sqrt(2.0 * b.accel * 1e-3)));
  const double v_new =
      speed_ < v_allow ? std::min(speed_ + b.accel * dt_s, v_allow) : std::max(speed_ - b.accel * dt_s, v_allow);
  s_ += 0.5 * (speed_ + v_new) * dt_s;
  speed_ = v_new;
  bool transition = false;
  while (count_ > 0 && s_ >= at(0).length) {
    const double over = s_ - at(0).length;
    finish_front();
    transition = true;
    if (count_ == 0) {
      s_ = 0;
      speed_ = 0;
    } else {
      s_ = std::min(over, at(0).length);
      speed_ = std::min(speed_, at(0).nominal);
    }
  }
  if (count_ > 0) {
    const Block& f = at(0);
    const double frac = s_ / f.length;
    for (int i = 0; i < limits_.axes; ++i) {
      pos_steps_[i] = f.start[i] + std::llround(static_cast<double>(f.target[i] - f.start[i]) * frac);
    }
  }
  SimAxes vel{};
  if (count_ > 0) {
    for (int i = 0; i < limits_.axes; ++i) vel[i] = at(0).unit[i] * speed_;
  }
  if (!transition) {
    for (int i = 0; i < limits_.axes; ++i) {
      peak_accel_[i] = std::max(peak_accel_[i], std::abs(vel[i] - last_vel_[i]) / dt_s);
    }
  }
  last_vel_ = vel;
}

void SimMotion::flush() {
  head_ = count_ = 0;
  s_ = 0;
  speed_ = 0;
  planned_end_ = pos_steps_;
  last_vel_ = {};
}

void SimMotion::set_position_steps(const SimSteps& s) {
  flush();
  pos_steps_ = s;
  planned_end_ = s;
}

}  // namespace cdpr::sim
