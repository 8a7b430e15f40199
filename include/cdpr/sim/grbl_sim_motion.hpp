// The simulated board's motion: a bounded planner of linear blocks and a real-time integrator
// with per-axis acceleration and rate limits, junction speeds from grbl's junction deviation,
// feed hold (decelerate to rest, resume later) and whole-step targets. Used by the simulated
// grbl board (sim/grbl_sim.hpp) from its own thread; pure computation, no I/O, no allocation
// after construction. Units: mm, mm/s, mm/s^2; positions are whole steps.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace cdpr::sim {

inline constexpr int kSimMaxAxes = 6;
using SimAxes = std::array<double, kSimMaxAxes>;
using SimSteps = std::array<std::int64_t, kSimMaxAxes>;

struct SimMotionLimits {
  int axes = 4;
  SimAxes steps_per_mm{250, 250, 250, 250, 250, 250};
  SimAxes max_rate_mm_s{500.0 / 60, 500.0 / 60, 500.0 / 60, 500.0 / 60, 500.0 / 60, 500.0 / 60};
  SimAxes accel_mm_s2{10, 10, 10, 10, 10, 10};
  double junction_deviation_mm = 0.01;
  /// Axes whose travel does not count in the feed length (grblHAL rotary axes), bit i = axis i.
  unsigned rotary_mask = 0;
};

class SimMotion {
 public:
  explicit SimMotion(std::size_t planner_blocks);

  void set_limits(const SimMotionLimits& l) { limits_ = l; }
  const SimMotionLimits& limits() const { return limits_; }

  bool planner_full() const { return count_ == blocks_.size(); }
  std::size_t planner_free() const { return blocks_.size() - count_; }
  bool idle() const { return count_ == 0; }
  /// Adds a block to absolute target `target_mm` (rounded to whole steps) at feed mm/min
  /// (feed <= 0: rapid at the axes' max rates). Returns false if the planner is full; a block
  /// of zero steps is dropped (true).
  bool add_block(const SimAxes& target_mm, double feed_mm_min);

  /// Advances the motion by dt_s of real time.
  void step(double dt_s);

  void hold(bool on) { hold_ = on; }
  bool holding() const { return hold_; }
  /// Hold requested and the axes are at rest.
  bool hold_complete() const { return hold_ && speed_ == 0.0; }
  bool moving() const { return speed_ > 0.0 || (count_ > 0 && !hold_); }
  /// Drops every block; the position stays where the axes are now (rounded to whole steps).
  void flush();
  /// Sets the position (e.g. after a reset during motion the board keeps counting from here).
  void set_position_steps(const SimSteps& s);

  const SimSteps& position_steps() const { return pos_steps_; }
  SimAxes position_mm() const;
  double speed_mm_s() const { return speed_; }
  /// Largest per-axis acceleration seen so far (for tests of the limits), mm/s^2, per axis.
  const SimAxes& peak_accel_mm_s2() const { return peak_accel_; }

 private:
  struct Block {
    SimSteps start{}, target{};
    SimAxes delta_mm{};  ///< target - start
    SimAxes unit{};      ///< axis mm per mm of block parameter
    double length = 0;   ///< parameter length (feed length), mm
    double nominal = 0;  ///< mm/s along the parameter
    double accel = 0;    ///< mm/s^2 along the parameter
    double junction = 0; ///< largest speed entering this block from the previous one
  };
  Block& at(std::size_t k) { return blocks_[(head_ + k) % blocks_.size()]; }
  void replan();
  void finish_front();

  SimMotionLimits limits_;
  std::vector<Block> blocks_;
  std::vector<double> entry_max_;
  std::size_t head_ = 0, count_ = 0;
  SimSteps pos_steps_{};   ///< whole steps (what the board reports)
  SimSteps planned_end_{}; ///< target of the last block
  double s_ = 0;           ///< progress along the front block
  double speed_ = 0;
  bool hold_ = false;
  SimAxes last_vel_{};
  SimAxes peak_accel_{};
};

}  // namespace cdpr::sim
