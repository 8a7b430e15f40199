// Synthetic calibration samples from a known ("true") robot model, for tests, benchmarks and
// demos: exact or noisy motor steps and camera positions with Gaussian noise and optional gross
// outliers, all from a seeded generator (same seed, same samples). Millimetres; any thread.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "cdpr/calib/samples.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib {

struct SyntheticOptions {
  bool camera = true;               ///< fill x_mm, y_mm
  double camera_noise_mm = 0.1;     ///< 1-sigma per axis
  double step_noise_steps = 0.0;    ///< 1-sigma added before rounding to whole steps
  double outlier_fraction = 0.0;    ///< this share of the rows gets a gross camera error
  double outlier_min_mm = 20.0;
  double outlier_max_mm = 80.0;
  std::uint64_t seed = 1;
};

struct SyntheticSamples {
  std::vector<CalibrationSample> samples;
  std::vector<int> outlier_rows;  ///< ascending
};

SyntheticSamples make_synthetic_samples(const RobotModel& truth, const std::vector<Eigen::Vector2d>& poses_mm,
                                        const SyntheticOptions& options);

}  // namespace cdpr::calib
