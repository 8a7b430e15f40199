// Test double of the MotionLink seam shared by the controller tests: executes queued lines in
// (simulated) real time at their feed rates, axes moving linearly. Enough for mode logic; the
// real streaming is tested against the simulated grbl board. Test code, one thread.
#pragma once

#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

#include <cstdint>
#include <random>

#include <Eigen/Core>

#include "cdpr/control/controller.hpp"
#include "cdpr/control/motion_link.hpp"

namespace cdpr::test {

class BoardDouble : public control::MotionLink {
 public:
  explicit BoardDouble(const double* now_s) : now_s_(now_s) {}
  void poll() override {
    ++snap_.stats.status_reports;
    if (clear_left_ > 0 && --clear_left_ == 0) clear_outcome_ = clear_fault();
    const double now = *now_s_;
    while (!queue_.empty()) {
      Line& l = queue_.front();
      if (l.wait) {
        queue_.pop_front();
        continue;
      }
      if (l.start_s < 0) {
        l.start_s = std::max(now - 0.002, line_free_s_);
        l.from = snap_.reported_axis_mm;
        double d2 = 0;
        for (std::size_t k = 0; k < 4; ++k) d2 += (l.axis[k] - l.from[k]) * (l.axis[k] - l.from[k]);
        l.duration_s = std::sqrt(d2) / l.feed * 60.0;
      }
      const double f = l.duration_s > 0 ? std::min(1.0, (now - l.start_s) / l.duration_s) : 1.0;
      for (std::size_t k = 0; k < 4; ++k) snap_.reported_axis_mm[k] = l.from[k] + f * (l.axis[k] - l.from[k]);
      if (f < 1.0) break;
      line_free_s_ = l.start_s + l.duration_s;
      queue_.pop_front();
      ++snap_.stats.acks_ok;
    }
    using control::LinkState;
    snap_.state = snap_.fault != control::LinkFault::none ? LinkState::fault
                  : queue_.empty()                        ? LinkState::idle
                                                          : LinkState::running;
    snap_.lines_pending = queue_.size();
  }
  Result<void> queue_move(const std::array<double, 4>& axis_mm, double feed_mm_min) override {
    if (snap_.fault != control::LinkFault::none) return fail("link fault");
    if (!(feed_mm_min > 0)) return fail("bad feed");
    queue_.push_back({axis_mm, false, feed_mm_min});
    snap_.lines_pending = queue_.size();
    ++moves;
    return {};
  }
  Result<void> queue_wait_idle() override {
    queue_.push_back({{}, true, 0});
    return {};
  }
  std::size_t queue_space() const override { return 64 - queue_.size(); }
  bool drained() const override { return queue_.empty(); }
  void feed_hold() override {}
  void resume() override {}
  void stop() override { queue_.clear(); }
  void emergency_stop() override {
    queue_.clear();
    snap_.fault = control::LinkFault::emergency_stop;
    snap_.fault_reason = "emergency stop";
  }
  Result<void> clear_fault() override {
    snap_.fault = control::LinkFault::none;
    snap_.fault_reason.clear();
    return {};
  }
  /// With clear_polls > 0 a clear ends that many poll()s later, as a real board's reset and
  /// unlock take a while.
  void begin_clear_fault() override {
    if (clear_polls == 0) {
      clear_outcome_ = clear_fault();
      return;
    }
    clear_left_ = clear_polls;
  }
  const control::LinkSnapshot& snapshot() const override { return snap_; }
  void raise(control::LinkFault f, std::string why) {
    snap_.fault = f;
    snap_.fault_reason = std::move(why);
  }

  int moves = 0;
  int clear_polls = 0;
  control::LinkSnapshot snap_ = [] {
    control::LinkSnapshot s;
    s.state = control::LinkState::idle;
    s.position_valid = true;
    return s;
  }();

 private:
  struct Line {
    std::array<double, 4> axis;
    bool wait;
    double feed;
    double start_s = -1;
    double duration_s = 0;
    std::array<double, 4> from{};
  };
  const double* now_s_;
  double line_free_s_ = 0;
  int clear_left_ = 0;
  std::deque<Line> queue_;
};

/// The camera of the controller tests: a frame of the true pose plus N(0, 0.03 mm) noise at
/// 30 fps, delivered 50 ms after its capture time (simulated time, seeded).
class CameraDouble {
 public:
  explicit CameraDouble(std::uint32_t seed) : rng_(seed) {}
  /// One control tick at `now_s`: captures a frame when one is due (if `on`), delivers those
  /// old enough, returns the latest delivered measurement.
  template <class TruePose>
  const control::EffectorMeasurement& step(double now_s, TruePose&& true_pose, bool on = true) {
    if (on && now_s >= next_frame_s_) {
      next_frame_s_ += 1.0 / 30;
      control::EffectorMeasurement f;
      f.generation = ++generation_;
      f.frame_time_s = now_s;
      f.found = true;
      f.pose_mm = true_pose() + Eigen::Vector2d(noise_(rng_), noise_(rng_));
      f.sigma_mm = Eigen::Vector2d(0.03, 0.03);
      in_flight_.push_back(f);
    }
    while (!in_flight_.empty() && in_flight_.front().frame_time_s + 0.05 <= now_s) {  // 50 ms latency
      latest_ = in_flight_.front();
      in_flight_.pop_front();
    }
    return latest_;
  }
  const control::EffectorMeasurement& latest() const { return latest_; }

 private:
  std::mt19937 rng_;
  std::normal_distribution<double> noise_{0.0, 0.03};
  std::uint64_t generation_ = 0;
  double next_frame_s_ = 0;
  control::EffectorMeasurement latest_;
  std::deque<control::EffectorMeasurement> in_flight_;
};

}  // namespace cdpr::test
