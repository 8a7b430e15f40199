// Geometry calibration from a far start, over 20 seeds: the zero lengths 300-700 mm, independent
// per cable (the step counters zeroed wherever each cable was), and the configured anchors 25-50
// mm off. The fit converges to the truth, steps only and with the camera.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Geometry>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/synthetic_samples.hpp"
#include "calib_support.hpp"

namespace cdpr::calib {
namespace {

struct FarStart {
  Config given;  ///< what the user configured
  test::TrueRobot truth;
};

FarStart far_start(std::uint64_t seed) {
  FarStart f{test::nominal_config(), {}};
  f.truth = test::make_true_robot(f.given, seed, Eigen::Vector2d(470, 450));
  std::mt19937_64 rng(seed * 7919 + 1);
  std::uniform_real_distribution<double> l0(300.0, 700.0), angle(0.0, 2 * 3.14159265358979), radius(25.0, 50.0);
  std::array<double, kCables> zero{};
  for (double& z : zero) z = l0(rng);
  f.truth.drives.length_at_zero_steps_mm = zero;
  f.truth.model = *RobotModel::create(f.truth.robot, f.truth.drives);
  for (auto& a : f.given.robot.anchors_mm) {
    const double t = angle(rng), r = radius(rng);
    a = a + r * Eigen::Vector2d(std::cos(t), std::sin(t));
  }
  return f;
}


double closest_anchor_pair_mm(const std::array<Eigen::Vector2d, kCables>& a) {
  double d = 1e18;
  for (int i = 0; i < kCables; ++i) {
    for (int j = i + 1; j < kCables; ++j) d = std::min(d, (a[i] - a[j]).norm());
  }
  return d;
}

using test::in_gauge;

class FarStartSeeds : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(FarStartSeeds, StepsOnlyConvergesOrSaysTheStartIsTheProblem) {
  const FarStart f = far_start(GetParam());
  const RobotModel given = *RobotModel::create(f.given.robot, f.given.drives);
  CalibrationConfig cal;
  cal.cable_sigma_mm = 1.0 / given.steps_per_mm(0);
  const auto poses = *plan_calibration_poses(given, cal, 40, true);
  SyntheticOptions so;
  so.camera = false;
  so.step_noise_steps = 1.0;
  so.seed = GetParam() + 101;
  auto r = calibrate_geometry(f.given.robot, f.given.drives, cal, make_synthetic_samples(f.truth.model, poses, so).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  // Converged: no collapse (anchors on one point) and no blame on the data. Before the zero
  // lengths came from the travels, 10 of these 20 seeds rejected nearly every sample.
  EXPECT_GT(closest_anchor_pair_mm(r->robot.anchors_mm), 100.0) << r->message;
  EXPECT_EQ(r->message.find("rank deficient"), std::string::npos) << r->message;
  ASSERT_TRUE(r->usable) << r->message;
  const double spacing = (f.given.robot.anchors_mm[1] - f.given.robot.anchors_mm[0]).norm();
  const auto expected = in_gauge(f.truth.robot.anchors_mm, spacing);
  double worst = 0;
  for (int i = 0; i < kCables; ++i) worst = std::max(worst, (r->robot.anchors_mm[i] - expected[i]).norm());
  EXPECT_LT(worst, 0.5) << r->message;
  for (int i = 0; i < kCables; ++i) {
    // Zero lengths in the gauge's scale.
    const double scale = spacing / (f.truth.robot.anchors_mm[1] - f.truth.robot.anchors_mm[0]).norm();
    EXPECT_NEAR((*r->drives.length_at_zero_steps_mm)[i], scale * (*f.truth.drives.length_at_zero_steps_mm)[i], 0.5)
        << "cable " << i + 1;
  }
  std::printf("[ measured ] far start, steps only: worst anchor error %.4f mm, RMS %.4f mm\n", worst, r->rms_mm);
}

TEST_P(FarStartSeeds, CameraModeConverges) {
  const FarStart f = far_start(GetParam());
  const RobotModel given = *RobotModel::create(f.given.robot, f.given.drives);
  CalibrationConfig cal;
  cal.camera_sigma_mm = 0.1;
  cal.cable_sigma_mm = 0.3 / given.steps_per_mm(0);
  const auto poses = *plan_calibration_poses(given, cal, 30, false);
  SyntheticOptions so;
  so.seed = GetParam() + 202;
  auto r = calibrate_geometry(f.given.robot, f.given.drives, cal, make_synthetic_samples(f.truth.model, poses, so).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->usable) << r->message;
  double worst = 0;
  for (int i = 0; i < kCables; ++i) worst = std::max(worst, (r->robot.anchors_mm[i] - f.truth.robot.anchors_mm[i]).norm());
  EXPECT_LT(worst, 0.5) << r->message;
}

INSTANTIATE_TEST_SUITE_P(Seeds, FarStartSeeds, ::testing::Range<std::uint64_t>(300, 320));

}  // namespace
}  // namespace cdpr::calib
