// Geometry calibration against a known true robot (seeded synthetic data), issue 4 "What must hold".
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/synthetic_samples.hpp"
#include "calib_support.hpp"

namespace cdpr::calib {
namespace {

using test::in_gauge;
using test::make_true_robot;
using test::nominal_config;

// Steps are exact up to rounding (uniform +-0.5 step) in camera mode.
CalibrationConfig camera_settings(const RobotModel& m) {
  CalibrationConfig cal;
  cal.camera_sigma_mm = 0.1;
  cal.cable_sigma_mm = 0.3 / m.steps_per_mm(0);
  return cal;
}

double max_sigma(const GeometrySigma& s) {
  double m = 0;
  for (int i = 0; i < kCables; ++i) {
    m = std::max({m, s.anchors_mm[i].maxCoeff(), s.effective_diameter_mm[i], s.length_at_zero_steps_mm[i]});
  }
  return m;
}

class CameraMode : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(CameraMode, RecoversTrueGeometryAndRejectsOutliers) {
  const Config nominal = nominal_config();
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  const auto truth = make_true_robot(nominal, GetParam(), Eigen::Vector2d(310, 620));
  const CalibrationConfig cal = camera_settings(nominal_model);
  const auto poses = *plan_calibration_poses(nominal_model, cal, 30, false);
  SyntheticOptions so;
  so.camera_noise_mm = 0.1;
  so.outlier_fraction = 0.1;
  so.seed = GetParam() + 5;
  const SyntheticSamples data = make_synthetic_samples(truth.model, poses, so);
  ASSERT_EQ(data.outlier_rows.size(), 3u);

  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, data.samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->usable) << r->message;
  EXPECT_EQ(r->mode, "camera");
  EXPECT_EQ(r->rejected_rows, data.outlier_rows);
  ASSERT_TRUE(r->sigma.has_value());
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d err = r->robot.anchors_mm[i] - truth.robot.anchors_mm[i];
    EXPECT_LT(err.norm(), 0.2) << "anchor " << i;
    const double d_true = (*truth.drives.effective_diameter_mm)[i];
    const double d_err = (*r->drives.effective_diameter_mm)[i] - d_true;
    EXPECT_LT(std::abs(d_err) / d_true, 2e-4) << "diameter " << i;
    const double l_err = (*r->drives.length_at_zero_steps_mm)[i] - (*truth.drives.length_at_zero_steps_mm)[i];
    // The true values lie inside 3 sigma of the reported ones.
    EXPECT_LT(std::abs(err.x()), 3 * r->sigma->anchors_mm[i].x()) << "anchor " << i;
    EXPECT_LT(std::abs(err.y()), 3 * r->sigma->anchors_mm[i].y()) << "anchor " << i;
    EXPECT_LT(std::abs(d_err), 3 * r->sigma->effective_diameter_mm[i]) << "diameter " << i;
    EXPECT_LT(std::abs(l_err), 3 * r->sigma->length_at_zero_steps_mm[i]) << "zero length " << i;
  }
  EXPECT_LT(r->camera_rms_mm, 0.15);
  double worst_anchor = 0, worst_d = 0, worst_z = 0;
  for (int i = 0; i < kCables; ++i) {
    worst_anchor = std::max(worst_anchor, (r->robot.anchors_mm[i] - truth.robot.anchors_mm[i]).norm());
    const double d_true = (*truth.drives.effective_diameter_mm)[i];
    worst_d = std::max(worst_d, std::abs((*r->drives.effective_diameter_mm)[i] - d_true) / d_true);
    const double l_err = (*r->drives.length_at_zero_steps_mm)[i] - (*truth.drives.length_at_zero_steps_mm)[i];
    worst_z = std::max(worst_z, std::abs(l_err) / r->sigma->length_at_zero_steps_mm[i]);
  }
  std::printf("[ measured ] camera mode: worst anchor error %.4f mm, worst diameter error %.5f %%, worst zero-length "
              "error %.2f sigma, %zu of %zu outliers rejected, RMS %.4f mm\n",
              worst_anchor, 100 * worst_d, worst_z, r->rejected_rows.size(), data.outlier_rows.size(), r->rms_mm);
}

INSTANTIATE_TEST_SUITE_P(Seeds, CameraMode, ::testing::Values(42u, 43u, 44u, 45u));


class StepsOnly : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(StepsOnly, RecoversAnchorsUpToTheGauge) {
  const Config nominal = nominal_config();
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  const auto truth = make_true_robot(nominal, GetParam(), Eigen::Vector2d(478, 441));  // powered up near home
  CalibrationConfig cal;
  cal.cable_sigma_mm = 1.0 / nominal_model.steps_per_mm(0);
  const auto poses = *plan_calibration_poses(nominal_model, cal, 40, true);
  SyntheticOptions so;
  so.camera = false;
  so.step_noise_steps = 1.0;
  so.seed = GetParam() + 17;
  const SyntheticSamples data = make_synthetic_samples(truth.model, poses, so);
  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, data.samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->mode, "steps_only");
  EXPECT_TRUE(r->usable) << r->message;
  EXPECT_TRUE(r->rejected_rows.empty());
  ASSERT_EQ(r->undetermined.size(), 3u);  // position, rotation and scale, each said so
  EXPECT_NE(r->undetermined[2].find("scale"), std::string::npos);
  const auto expected = in_gauge(truth.robot.anchors_mm, (nominal.robot.anchors_mm[1] - nominal.robot.anchors_mm[0]).norm());
  for (int i = 0; i < kCables; ++i) {
    EXPECT_LT((r->robot.anchors_mm[i] - expected[i]).norm(), 0.5) << "anchor " << i;
  }
  double worst = 0;
  for (int i = 0; i < kCables; ++i) worst = std::max(worst, (r->robot.anchors_mm[i] - expected[i]).norm());
  std::printf("[ measured ] steps only: worst anchor error after gauge alignment %.4f mm\n", worst);
  EXPECT_EQ(r->robot.anchors_mm[0], Eigen::Vector2d(0, 0));
  EXPECT_EQ(r->robot.anchors_mm[1].y(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, StepsOnly, ::testing::Values(9u, 10u, 11u, 12u));

TEST(GeometryCalibration, PulleyModelEstimatesTheRadius) {
  Config nominal = nominal_config();
  nominal.robot.pulley_radius_mm = 25.0;
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  Config true_cfg = nominal;
  true_cfg.robot.pulley_radius_mm = 27.0;
  const auto truth = make_true_robot(true_cfg, 31, Eigen::Vector2d(420, 480));
  CalibrationConfig cal = camera_settings(nominal_model);
  cal.fit_pulley_radius = true;
  const auto poses = *plan_calibration_poses(nominal_model, cal, 30, false);
  SyntheticOptions so;
  so.seed = 8;
  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, make_synthetic_samples(truth.model, poses, so).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->usable) << r->message;
  ASSERT_TRUE(r->sigma && r->sigma->pulley_radius_mm);
  EXPECT_NEAR(r->robot.pulley_radius_mm, 27.0, 3 * *r->sigma->pulley_radius_mm);
  EXPECT_NEAR(r->robot.pulley_radius_mm, 27.0, 0.5);
  for (int i = 0; i < kCables; ++i) EXPECT_LT((r->robot.anchors_mm[i] - truth.robot.anchors_mm[i]).norm(), 0.5);
  std::printf("[ measured ] pulley radius %.4f mm (true 27), 1-sigma %.4f mm\n", r->robot.pulley_radius_mm,
              *r->sigma->pulley_radius_mm);
}

TEST(GeometryCalibration, PlannedPosesBeatARegularGrid) {
  const Config nominal = nominal_config();
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  const auto truth = make_true_robot(nominal, 3, Eigen::Vector2d(470, 450));
  const CalibrationConfig cal = camera_settings(nominal_model);
  const auto grid = test::regular_grid(nominal_model, 6, 5);
  ASSERT_EQ(grid.size(), 30u);
  const auto planned = *plan_calibration_poses(nominal_model, cal, static_cast<int>(grid.size()), false);
  SyntheticOptions so;
  so.seed = 23;
  auto run = [&](const std::vector<Eigen::Vector2d>& poses) {
    auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, make_synthetic_samples(truth.model, poses, so).samples);
    EXPECT_TRUE(r.has_value() && r->sigma.has_value());
    return max_sigma(*r->sigma);
  };
  const double planned_sigma = run(planned);
  const double grid_sigma = run(grid);
  RecordProperty("planned_worst_sigma_mm", std::to_string(planned_sigma));
  RecordProperty("grid_worst_sigma_mm", std::to_string(grid_sigma));
  std::printf("[ measured ] worst parameter 1-sigma: planned %.4f mm, 6x5 grid %.4f mm\n", planned_sigma, grid_sigma);
  EXPECT_LT(planned_sigma, grid_sigma);
  // The planner's own prediction agrees on the ranking.
  const auto ps = predicted_sigmas(nominal_model, cal, planned, false);
  const auto gs = predicted_sigmas(nominal_model, cal, grid, false);
  ASSERT_FALSE(ps.empty());
  ASSERT_FALSE(gs.empty());
  EXPECT_LT(*std::max_element(ps.begin(), ps.end()), *std::max_element(gs.begin(), gs.end()));
}

TEST(GeometryCalibration, PosesOnALineAreRankDeficientAndNamed) {
  const Config nominal = nominal_config();
  const auto truth = make_true_robot(nominal, 4, Eigen::Vector2d(470, 450));
  // Every pose on the vertical line x = 470: nothing tells anchor x from cable length changes
  // along x, and steps-only data then cannot fix the geometry.
  std::vector<Eigen::Vector2d> poses;
  for (int k = 0; k < 30; ++k) poses.emplace_back(470.0, 150.0 + 20.0 * k);
  SyntheticOptions so;
  so.camera = false;
  so.seed = 2;
  CalibrationConfig cal;
  cal.min_spread_fraction = 0;  // the rank check, not the spread gate, must catch this
  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, make_synthetic_samples(truth.model, poses, so).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->usable);
  EXPECT_FALSE(r->sigma.has_value());
  const auto rank = std::find_if(r->reasons.begin(), r->reasons.end(),
                                 [](const auto& s) { return s.starts_with("rank deficient: the data cannot determine"); });
  ASSERT_NE(rank, r->reasons.end()) << r->message;
  EXPECT_NE(rank->find("robot.anchors_mm"), std::string::npos) << *rank;
  EXPECT_EQ(rank->find("nan"), std::string::npos) << *rank;
  std::printf("[ measured ] %s\n", rank->c_str());
}

TEST(GeometryCalibration, QualityGatesGiveReasonsNotErrors) {
  const Config nominal = nominal_config();
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  const auto truth = make_true_robot(nominal, 8, Eigen::Vector2d(400, 500));
  CalibrationConfig cal = camera_settings(nominal_model);
  cal.min_samples = 50;
  cal.max_rms_mm = 0.01;
  cal.max_residual_mm = 0.02;
  // 20 poses in a small patch: too few samples, too little spread.
  std::vector<Eigen::Vector2d> poses;
  for (int k = 0; k < 20; ++k) poses.emplace_back(400.0 + 10.0 * (k % 5), 400.0 + 10.0 * (k / 5));
  SyntheticOptions so;
  so.seed = 4;
  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, make_synthetic_samples(truth.model, poses, so).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->usable);
  auto has = [&](const std::string& what) {
    return std::any_of(r->reasons.begin(), r->reasons.end(), [&](const auto& s) { return s.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(has("calibration.min_samples")) << r->message;
  EXPECT_TRUE(has("calibration.min_spread_fraction")) << r->message;
  EXPECT_TRUE(has("calibration.max_rms_mm")) << r->message;
  for (const auto& s : r->reasons) EXPECT_EQ(s.find("nan"), std::string::npos) << s;
}

TEST(GeometryCalibration, StructurallyBadInputIsAnError) {
  const Config nominal = nominal_config();
  const RobotModel m = *RobotModel::create(nominal.robot, nominal.drives);
  SyntheticOptions so;
  std::vector<Eigen::Vector2d> few(10, Eigen::Vector2d(300, 300));
  for (int k = 0; k < 10; ++k) few[k].x() += 30.0 * k;
  auto r = calibrate_geometry(nominal.robot, nominal.drives, {}, make_synthetic_samples(m, few, so).samples);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("10 samples for 16 geometry parameters"), std::string::npos) << r.error().message;

  const std::vector<Eigen::Vector2d> one(40, Eigen::Vector2d(300, 400));
  r = calibrate_geometry(nominal.robot, nominal.drives, {}, make_synthetic_samples(m, one, so).samples);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("all 40 samples are at one pose"), std::string::npos) << r.error().message;

  auto data = make_synthetic_samples(m, test::regular_grid(m, 6, 5), so).samples;
  data[7].camera_mm->y() = std::numeric_limits<double>::quiet_NaN();
  r = calibrate_geometry(nominal.robot, nominal.drives, {}, data);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("row 7, column y_mm"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace cdpr::calib
