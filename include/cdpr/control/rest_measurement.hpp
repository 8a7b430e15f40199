// A measurement of the effector at rest from camera frames: settle detection and averaging as
// long as the noise requires. After a move the platform may still swing (a cable going taut
// or slack, vibration); instead of waiting a fixed time, frames are kept while they agree with
// each other within the noise each frame reports, and the measurement is done once enough agree
// that their mean is as precise as asked. A frame that disagrees drops the oldest ones (the
// robot was still moving when they were taken). Millimetres; fixed storage, no allocation;
// one thread (the control thread).
#pragma once

#include <array>

#include <Eigen/Core>

namespace cdpr::control {

class RestMeasurement {
 public:
  /// Most frames kept; more are never needed (frames_per_measurement caps it lower).
  static constexpr int kMaxFrames = 32;

  /// `tolerance_sigma`: frames agree when each lies within this many of its own sigmas of their
  /// mean. `target_sigma_mm`: done when the mean's sigma (mean frame sigma / sqrt(n)) is at most
  /// this, with at least `min_frames`; done at `max_frames` agreeing frames whatever the sigma.
  RestMeasurement(double tolerance_sigma, double target_sigma_mm, int min_frames, int max_frames);

  void reset() { count_ = 0; }
  /// Adds one frame (its position and per-axis 1-sigma, averaged over the axes); true when the
  /// frames kept now make a measurement (read mean() and sigma()).
  bool add(const Eigen::Vector2d& pose_mm, double sigma_mm);
  int frames() const { return count_; }
  Eigen::Vector2d mean() const;
  /// 1-sigma of mean(): the frames' mean sigma / sqrt(n).
  double sigma() const;

 private:
  bool agree() const;
  void drop_oldest();

  double tolerance_sigma_;
  double target_sigma_mm_;
  int min_frames_;
  int max_frames_;
  std::array<Eigen::Vector2d, kMaxFrames> pose_{};
  std::array<double, kMaxFrames> sigma_{};
  int count_ = 0;
};

}  // namespace cdpr::control
