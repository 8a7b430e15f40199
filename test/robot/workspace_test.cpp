// Workspace limits and the cable tension distribution.
#include <gtest/gtest.h>

#include "cdpr/config/config.hpp"
#include "cdpr/robot/tensions.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr {
namespace {

RobotModel default_model(Config* out = nullptr) {
  Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  if (out) *out = c;
  return *RobotModel::create(c.robot, c.drives);
}

TEST(Workspace, InsideWithMarginIsAccepted) {
  const RobotModel m = default_model();
  EXPECT_TRUE(check_pose_geometry(m, m.home_mm()).ok);
  EXPECT_TRUE(check_pose_feasible(m, m.home_mm()).ok);
  EXPECT_NEAR(distance_inside_anchor_polygon_mm(m, Eigen::Vector2d(470, 450)), 450.0, 1e-9);
}

TEST(Workspace, EdgeMarginAndLengthLimitsAreRefusedWithReasons) {
  const RobotModel m = default_model();
  const WorkspaceCheck near_edge = check_pose_geometry(m, Eigen::Vector2d(30, 450));
  EXPECT_FALSE(near_edge.ok);
  EXPECT_EQ(near_edge.reason,
            "(30.000, 450.000) mm is outside the workspace: 30.000 mm from the anchor polygon's edge, in the 60.000 mm "
            "margin kept free along it");
  EXPECT_EQ(near_edge.limit, WorkspaceLimit::margin);
  const WorkspaceCheck outside = check_pose_geometry(m, Eigen::Vector2d(-100, 450));
  EXPECT_FALSE(outside.ok);
  EXPECT_EQ(outside.reason,
            "(-100.000, 450.000) mm is outside the workspace: beyond the anchor polygon's edge by 100.000 mm (the "
            "workspace ends 60.000 mm inside it)");
  EXPECT_EQ(check_pose_geometry(m, Eigen::Vector2d(std::nan(""), 450)).limit, WorkspaceLimit::not_finite);

  Config c;
  default_model(&c);
  c.robot.cable_max_mm = 700;
  const RobotModel short_cables = *RobotModel::create(c.robot, c.drives);
  const WorkspaceCheck far = check_pose_geometry(short_cables, Eigen::Vector2d(100, 100));
  EXPECT_FALSE(far.ok);
  EXPECT_EQ(far.reason, "(100.000, 100.000) mm is outside the workspace: cable 2 would be 845.931 mm, outside [100.000, 700.000] mm");
  EXPECT_EQ(far.limit, WorkspaceLimit::cable_length);
}

TEST(Tensions, EquilibriumWithinLimits) {
  const RobotModel m = default_model();
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(470, 450), Eigen::Vector2d(150, 150), Eigen::Vector2d(800, 780)}) {
    const TensionResult t = distribute_tensions(m, p);
    ASSERT_TRUE(t.feasible) << t.reason;
    const Eigen::Matrix<double, 2, 4> a = -m.jacobian(p).transpose();
    EXPECT_LT((a * t.tensions_N + m.robot().external_force_N).norm(), 1e-9);
    EXPECT_GE(t.tensions_N.minCoeff(), m.robot().tension_min_N - 1e-9);
    EXPECT_LE(t.tensions_N.maxCoeff(), m.robot().tension_max_N + 1e-9);
  }
}

TEST(Tensions, InfeasibleIsAResultNotAnError) {
  Config c;
  default_model(&c);
  c.robot.tension_min_N = 1;
  c.robot.tension_max_N = 20;
  const RobotModel m = *RobotModel::create(c.robot, c.drives);
  // 200 N downward near the top edge: the upper cables cannot hold it within 20 N.
  const TensionResult t = distribute_tensions(m, Eigen::Vector2d(470, 80), Eigen::Vector2d(0, 200));
  EXPECT_FALSE(t.feasible);
  EXPECT_FALSE(t.reason.empty());
  // The same load at home is also too much for 20 N cables, a light one is fine.
  EXPECT_TRUE(distribute_tensions(m, Eigen::Vector2d(470, 450), Eigen::Vector2d(0, 5)).feasible);
}

TEST(Tensions, PicksTheMiddleOfTheRangeWhenUnconstrained) {
  const RobotModel m = default_model();
  // Zero force at the symmetric home: all four tensions equal the middle of the range.
  const TensionResult t = distribute_tensions(m, m.home_mm(), Eigen::Vector2d::Zero());
  ASSERT_TRUE(t.feasible);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(t.tensions_N[i], 152.5, 1e-9);
}

}  // namespace
}  // namespace cdpr
