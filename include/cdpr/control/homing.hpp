// Camera-in-the-loop homing: the starting paper's "measure, correct, repeat", made faster.
//
// The paper commands the measured error directly (next = command + (target - measured)); with a
// model whose scale is off that converges only linearly. Here the map from commanded to
// measured poses is learned as it goes (Broyden's rank-one update of its 2x2 Jacobian, starting
// at identity), so a scale or rotation error is corrected in one or two iterations; updates are
// skipped when the step is too small for the camera noise to tell it apart.
//
// Pure logic, no I/O: the caller moves the robot to command_mm(), waits for it to settle,
// averages a few frames and passes the measurement to update(). Control thread; no allocation.
#pragma once

#include <array>
#include <string_view>

#include <Eigen/Core>

#include "cdpr/control/servo_options.hpp"

namespace cdpr::control {

enum class HomingState { moving, done, failed };

struct HomingIteration {
  Eigen::Vector2d commanded_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_mm = Eigen::Vector2d::Zero();
  double error_mm = 0;  ///< |target - measured|
};

class Homing {
 public:
  static constexpr int kMaxIterations = 100;

  /// `start_command_mm` is where the robot was told to be when the first measurement is taken.
  Homing(const ServoConfig& cfg, const Eigen::Vector2d& target_mm, const Eigen::Vector2d& start_command_mm);

  /// Feeds the measurement taken at command_mm(). Returns the new state; when `moving`,
  /// command_mm() is the next pose to go to.
  HomingState update(const Eigen::Vector2d& measured_mm, double sigma_mm);

  HomingState state() const { return state_; }
  const Eigen::Vector2d& command_mm() const { return command_mm_; }
  const Eigen::Vector2d& target_mm() const { return target_mm_; }
  /// Number of measurements taken so far (the paper's iteration count).
  int iterations() const { return count_; }
  const HomingIteration& iteration(int i) const { return history_[static_cast<std::size_t>(i)]; }
  double last_error_mm() const { return count_ > 0 ? history_[static_cast<std::size_t>(count_ - 1)].error_mm : -1.0; }
  /// Why homing failed (static text); empty otherwise.
  std::string_view failure() const { return failure_; }
  /// Failed only because the error stayed above the tolerance for every measurement allowed.
  bool out_of_iterations() const { return out_of_iterations_; }

 private:
  ServoConfig cfg_;
  bool out_of_iterations_ = false;
  Eigen::Vector2d target_mm_;
  Eigen::Vector2d command_mm_;
  Eigen::Matrix2d map_ = Eigen::Matrix2d::Identity();  ///< d measured / d commanded
  std::array<HomingIteration, kMaxIterations> history_{};
  int count_ = 0;
  HomingState state_ = HomingState::moving;
  std::string_view failure_;
};

}  // namespace cdpr::control
