// The poses `cdpr ctl verify` checks a calibration at: random, repeatable, feasible, and never
// one of the poses a calibration measures.
#include <gtest/gtest.h>

#include <cmath>

#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/robot/workspace.hpp"
#include "calib_support.hpp"

namespace cdpr::calib {
namespace {

RobotModel nominal_model() {
  const Config c = test::nominal_config();
  return *RobotModel::create(c.robot, c.drives);
}

TEST(VerificationPoses, AreFeasibleAndAwayFromEveryPoseACalibrationCanChoose) {
  const RobotModel model = nominal_model();
  CalibrationConfig cal;
  const auto poses = plan_verification_poses(model, cal, 30, 1, model.home_mm());
  ASSERT_TRUE(poses.has_value()) << poses.error().message;
  ASSERT_EQ(poses->size(), 30u);
  const auto grid = candidate_poses(model, cal.plan_grid_mm);
  const auto calibration = *plan_calibration_poses(model, cal, 30, false);
  double nearest_mm = INFINITY;
  for (const auto& p : *poses) {
    EXPECT_TRUE(check_pose_feasible(model, p).ok) << p.transpose();
    for (const auto& g : grid) nearest_mm = std::min(nearest_mm, (p - g).norm());
    for (const auto& c : calibration) EXPECT_GT((p - c).norm(), 0.25 * cal.plan_grid_mm - 1e-9);
  }
  EXPECT_GE(nearest_mm, 0.25 * cal.plan_grid_mm - 1e-9);
}

TEST(VerificationPoses, TheSameSeedGivesTheSamePosesAnotherSeedOthers) {
  const RobotModel model = nominal_model();
  const CalibrationConfig cal;
  const auto a = *plan_verification_poses(model, cal, 10, 7, model.home_mm());
  const auto b = *plan_verification_poses(model, cal, 10, 7, model.home_mm());
  const auto c = *plan_verification_poses(model, cal, 10, 8, model.home_mm());
  ASSERT_EQ(a.size(), 10u);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  double moved_mm = 0;
  for (std::size_t i = 0; i < a.size(); ++i) moved_mm += (a[i] - c[i]).norm();
  EXPECT_GT(moved_mm, 100.0);
}

TEST(VerificationPoses, SpreadOverTheWorkspace) {
  const RobotModel model = nominal_model();
  const auto poses = *plan_verification_poses(model, CalibrationConfig{}, 30, 3, model.home_mm());
  Eigen::Vector2d lo = poses.front(), hi = lo;
  for (const auto& p : poses) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // Random over the feasible area, not clustered around the start.
  EXPECT_GT(hi.x() - lo.x(), 300.0);
  EXPECT_GT(hi.y() - lo.y(), 300.0);
}

TEST(VerificationPoses, ANonPositiveCountIsRefused) {
  const RobotModel model = nominal_model();
  const auto r = plan_verification_poses(model, CalibrationConfig{}, 0, 1, model.home_mm());
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("at least 1"), std::string::npos);
}

}  // namespace
}  // namespace cdpr::calib
