// The robot model: geometry and drives from the config, inverse and forward kinematics,
// Jacobian and the steps <-> cable length conversion. Pure computation; const methods are
// safe from any thread and never allocate (fixed-size Eigen types only).
//
// Cable lengths are absolute (exit point to attachment). Motor targets are always computed
// from absolute lengths, `steps = round(direction * (L - L0) * steps_per_mm)`, so repeated
// moves never accumulate rounding.
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/cable_geometry.hpp"
#include "cdpr/robot/robot_options.hpp"

namespace cdpr {

using CableLengths = Eigen::Matrix<double, kCables, 1>;
using Jacobian = Eigen::Matrix<double, kCables, 2>;  ///< d L_i / d (x, y)
using MotorSteps = std::array<std::int64_t, kCables>;

/// Forward kinematics outcome. A set of lengths no pose can produce is reported by its
/// residual, never silently averaged away.
struct ForwardResult {
  Eigen::Vector2d pose_mm = Eigen::Vector2d::Zero();
  CableLengths residual_mm = CableLengths::Zero();  ///< model length - given length, per cable
  double residual_rms_mm = 0;
  double residual_max_mm = 0;
  int iterations = 0;
  bool converged = false;
};

/// Steps per mm of cable: full_steps * microsteps * gear / (pi * effective_diameter).
double steps_per_mm(const DrivesConfig& drives, double effective_diameter_mm);

class RobotModel {
 public:
  /// Builds a model from a finalized config (load_config() does that). Fails on a config
  /// whose home pose is not a valid cable configuration.
  static Result<RobotModel> create(const RobotConfig& robot, const DrivesConfig& drives);

  CableLengths lengths_mm(const Eigen::Vector2d& pose_mm) const;
  Jacobian jacobian(const Eigen::Vector2d& pose_mm) const;
  CableGeometry cable(int i, const Eigen::Vector2d& pose_mm) const;

  /// Damped Gauss-Newton (Levenberg-Marquardt) on the four lengths, at most `max_iterations`.
  /// Non-finite input gives converged = false and the guess back.
  ForwardResult forward(const CableLengths& lengths_mm, const Eigen::Vector2d& guess_mm,
                        int max_iterations = 50) const;
  ForwardResult forward(const CableLengths& lengths_mm) const { return forward(lengths_mm, home_mm()); }

  double steps_per_mm(int i) const { return steps_per_mm_[i]; }
  MotorSteps steps_for_lengths(const CableLengths& lengths_mm) const;
  CableLengths lengths_for_steps(const MotorSteps& steps) const;
  /// Board axis positions (grbl X Y Z A, mm of cable change on the step grid) for motor steps:
  /// steps / steps_per_mm. The firmware rounds them back to exactly these steps.
  std::array<double, kCables> axis_mm_for_steps(const MotorSteps& steps) const;
  /// The motor steps a board reports as axis positions (nearest step).
  MotorSteps steps_for_axis_mm(const std::array<double, kCables>& axis_mm) const;
  MotorSteps steps_for_pose(const Eigen::Vector2d& pose_mm) const { return steps_for_lengths(lengths_mm(pose_mm)); }

  const CableLengths& length_at_zero_steps_mm() const { return length_at_zero_mm_; }
  Eigen::Vector2d home_mm() const { return *robot_.home_mm; }
  const RobotConfig& robot() const { return robot_; }
  const DrivesConfig& drives() const { return drives_; }

 private:
  RobotConfig robot_;
  DrivesConfig drives_;
  std::array<Eigen::Vector2d, kCables> inlet_{};
  std::array<double, kCables> steps_per_mm_{};
  CableLengths length_at_zero_mm_ = CableLengths::Zero();
};

}  // namespace cdpr
