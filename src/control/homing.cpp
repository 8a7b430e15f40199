#include "cdpr/control/homing.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace cdpr::control {

Homing::Homing(const ServoConfig& cfg, const Eigen::Vector2d& target_mm, const Eigen::Vector2d& start_command_mm)
    : cfg_(cfg), target_mm_(target_mm), command_mm_(start_command_mm) {}

HomingState Homing::update(const Eigen::Vector2d& measured_mm, double sigma_mm) {
  if (state_ != HomingState::moving) return state_;
  if (!measured_mm.allFinite()) {
    state_ = HomingState::failed;
    failure_ = "the camera measurement is not a finite number";
    return state_;
  }
  HomingIteration& it = history_[static_cast<std::size_t>(count_)];
  it.commanded_mm = command_mm_;
  it.measured_mm = measured_mm;
  it.error_mm = (target_mm_ - measured_mm).norm();
  ++count_;

  if (count_ >= 2) {
    // Broyden: make the map reproduce the last observed pair of moves. Only trust moves well
    // above the measurement noise, else noise would be learned as geometry.
    const HomingIteration& prev = history_[static_cast<std::size_t>(count_ - 2)];
    const Eigen::Vector2d dc = it.commanded_mm - prev.commanded_mm;
    const Eigen::Vector2d dm = it.measured_mm - prev.measured_mm;
    if (dc.norm() > 20.0 * std::max(sigma_mm, 1e-3)) {
      const Eigen::Matrix2d updated = map_ + (dm - map_ * dc) * dc.transpose() / dc.squaredNorm();
      // A map far from a small perturbation of identity means a bad measurement: keep the old one.
      if (updated.allFinite() && std::abs(updated.determinant()) > 0.5 && (updated - Eigen::Matrix2d::Identity()).norm() < 0.5) {
        map_ = updated;
      }
    }
  }

  if (it.error_mm <= cfg_.homing_tolerance_mm) {
    state_ = HomingState::done;
    return state_;
  }
  if (count_ >= std::min(cfg_.homing_max_iterations, kMaxIterations)) {
    state_ = HomingState::failed;
    failure_ = "the camera-measured error stayed above servo.homing_tolerance_mm for servo.homing_max_iterations measurements";
    out_of_iterations_ = true;
    return state_;
  }
  Eigen::Vector2d step = map_.partialPivLu().solve(target_mm_ - measured_mm);
  if (!step.allFinite()) step = target_mm_ - measured_mm;
  if (step.norm() > cfg_.max_correction_mm) {
    state_ = HomingState::failed;
    failure_ = "the measured error exceeds servo.max_correction_mm: check the calibration and the camera";
    return state_;
  }
  command_mm_ += step;
  return state_;
}

}  // namespace cdpr::control
