#include "cdpr/control/rest_measurement.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::control {

RestMeasurement::RestMeasurement(double tolerance_sigma, double target_sigma_mm, int min_frames, int max_frames)
    : tolerance_sigma_(tolerance_sigma),
      target_sigma_mm_(target_sigma_mm),
      max_frames_(std::clamp(max_frames, 1, kMaxFrames)) {
  min_frames_ = std::clamp(min_frames, 1, max_frames_);
}

Eigen::Vector2d RestMeasurement::mean() const {
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  for (int i = 0; i < count_; ++i) s += pose_[static_cast<std::size_t>(i)];
  return count_ > 0 ? Eigen::Vector2d(s / count_) : s;
}

double RestMeasurement::sigma() const {
  double s = 0;
  for (int i = 0; i < count_; ++i) s += sigma_[static_cast<std::size_t>(i)];
  return count_ > 0 ? s / count_ / std::sqrt(static_cast<double>(count_)) : 0.0;
}

bool RestMeasurement::agree() const {
  const Eigen::Vector2d m = mean();
  for (int i = 0; i < count_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    // A frame's distance from the mean of n frames: sigma * sqrt((n-1)/n) per axis when at rest.
    if ((pose_[k] - m).norm() > tolerance_sigma_ * std::max(sigma_[k], 1e-6)) return false;
  }
  return true;
}

void RestMeasurement::drop_oldest() {
  for (int i = 1; i < count_; ++i) {
    pose_[static_cast<std::size_t>(i - 1)] = pose_[static_cast<std::size_t>(i)];
    sigma_[static_cast<std::size_t>(i - 1)] = sigma_[static_cast<std::size_t>(i)];
  }
  --count_;
}

bool RestMeasurement::add(const Eigen::Vector2d& pose_mm, double sigma_mm) {
  if (count_ == max_frames_) drop_oldest();
  pose_[static_cast<std::size_t>(count_)] = pose_mm;
  sigma_[static_cast<std::size_t>(count_)] = sigma_mm;
  ++count_;
  // Still moving (or a frame off): the older frames go until the rest agree; the newest stays.
  while (count_ > 1 && !agree()) drop_oldest();
  if (count_ < min_frames_) return false;
  return count_ >= max_frames_ || sigma() <= target_sigma_mm_;
}

}  // namespace cdpr::control
