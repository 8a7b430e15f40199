#include "cdpr/calib/synthetic_samples.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "cdpr/core/units.hpp"

namespace cdpr::calib {

SyntheticSamples make_synthetic_samples(const RobotModel& truth, const std::vector<Eigen::Vector2d>& poses_mm,
                                        const SyntheticOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  SyntheticSamples out;
  for (const auto& q : poses_mm) {
    CalibrationSample s;
    const CableLengths l = truth.lengths_mm(q);
    for (int i = 0; i < kCables; ++i) {
      const double exact = truth.drives().direction[i] * (l[i] - truth.length_at_zero_steps_mm()[i]) *
                           truth.steps_per_mm(i);
      s.steps[i] = std::llround(exact + o.step_noise_steps * gauss(rng));
    }
    if (o.camera) s.camera_mm = q + o.camera_noise_mm * Eigen::Vector2d(gauss(rng), gauss(rng));
    out.samples.push_back(s);
  }
  const int n = static_cast<int>(poses_mm.size());
  const int outliers = o.camera ? static_cast<int>(std::lround(o.outlier_fraction * n)) : 0;
  std::vector<int> rows(n);
  std::iota(rows.begin(), rows.end(), 0);
  std::shuffle(rows.begin(), rows.end(), rng);
  rows.resize(static_cast<std::size_t>(outliers));
  std::sort(rows.begin(), rows.end());
  for (int r : rows) {
    const double size = o.outlier_min_mm + (o.outlier_max_mm - o.outlier_min_mm) * uniform(rng);
    const double angle = 2.0 * kPi * uniform(rng);
    *out.samples[r].camera_mm += size * Eigen::Vector2d(std::cos(angle), std::sin(angle));
  }
  out.outlier_rows = rows;
  return out;
}

}  // namespace cdpr::calib
