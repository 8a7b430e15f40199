// Inverse/forward kinematics, Jacobian and drives of the robot model, for both cable models.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cdpr/config/config.hpp"
#include "cdpr/core/units.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr {
namespace {

RobotModel make_model(double pulley_radius_mm = 0.0, bool offsets = false) {
  Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  c.robot.pulley_radius_mm = pulley_radius_mm;
  if (offsets) {
    c.robot.platform_offsets_mm = {Eigen::Vector2d(-40, -40), Eigen::Vector2d(40, -40), Eigen::Vector2d(40, 40),
                                   Eigen::Vector2d(-40, 40)};
  }
  auto m = RobotModel::create(c.robot, c.drives);
  EXPECT_TRUE(m.has_value()) << (m ? "" : m.error().message);
  return *m;
}

struct ModelCase {
  const char* name;
  double radius_mm;
  bool offsets;
};

class Kinematics : public testing::TestWithParam<ModelCase> {};

TEST_P(Kinematics, InverseThenForwardRoundTripsOverTheWorkspace) {
  const RobotModel model = make_model(GetParam().radius_mm, GetParam().offsets);
  int checked = 0;
  for (double x = 60; x <= 880; x += 41) {
    for (double y = 60; y <= 840; y += 39) {
      const Eigen::Vector2d p(x, y);
      if (!check_pose_geometry(model, p).ok) continue;
      const ForwardResult f = model.forward(model.lengths_mm(p));
      ASSERT_TRUE(f.converged) << x << "," << y;
      EXPECT_LT((f.pose_mm - p).norm(), 1e-9) << x << "," << y;
      EXPECT_LT(f.residual_max_mm, 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
}

TEST_P(Kinematics, OneCableFiveMillimetresOffIsReportedNotAveraged) {
  const RobotModel model = make_model(GetParam().radius_mm, GetParam().offsets);
  for (int cable = 0; cable < kCables; ++cable) {
    CableLengths l = model.lengths_mm(Eigen::Vector2d(300, 500));
    l[cable] += 5.0;
    const ForwardResult f = model.forward(l);
    EXPECT_GT(f.residual_max_mm, 1.0) << "cable " << cable;
  }
}

TEST_P(Kinematics, JacobianMatchesFiniteDifferences) {
  const RobotModel model = make_model(GetParam().radius_mm, GetParam().offsets);
  const double h = 1e-6;
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(470, 450), Eigen::Vector2d(150, 200), Eigen::Vector2d(800, 760)}) {
    const Jacobian j = model.jacobian(p);
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      d[axis] = h;
      const CableLengths num = (model.lengths_mm(p + d) - model.lengths_mm(p - d)) / (2 * h);
      EXPECT_LT((num - j.col(axis)).norm(), 1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Models, Kinematics,
                         testing::Values(ModelCase{"point", 0.0, false}, ModelCase{"pulley", 25.0, false},
                                         ModelCase{"pulley_offsets", 25.0, true}),
                         [](const auto& tp) { return std::string(tp.param.name); });

TEST(Kinematics, PulleyModelReducesToPointModel) {
  const RobotModel point = make_model(0.0);
  const RobotModel tiny = make_model(1e-7);
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(470, 450), Eigen::Vector2d(100, 820)}) {
    EXPECT_LT((point.lengths_mm(p) - tiny.lengths_mm(p)).cwiseAbs().maxCoeff(), 1e-6);
  }
  // A real pulley adds wrap: lengths differ by millimetres, not nanometres.
  const RobotModel real = make_model(25.0);
  EXPECT_GT((point.lengths_mm(Eigen::Vector2d(470, 450)) - real.lengths_mm(Eigen::Vector2d(470, 450))).cwiseAbs().maxCoeff(), 1.0);
}

TEST(Kinematics, HomeLengthsAreEqualOnTheSymmetricRobot) {
  const RobotModel model = make_model();
  const CableLengths l = model.lengths_mm(model.home_mm());
  for (int i = 1; i < kCables; ++i) EXPECT_NEAR(l[i], l[0], 1e-12);
  EXPECT_NEAR(l[0], std::hypot(470.0, 450.0), 1e-12);
  EXPECT_EQ(model.steps_for_pose(model.home_mm()), (MotorSteps{0, 0, 0, 0}));
}

TEST(Drives, StepsPerMillimetre) {
  DrivesConfig d;
  EXPECT_NEAR(steps_per_mm(d, 63.5), 200.0 * 16 * 10 / (kPi * 63.5), 1e-12);
  EXPECT_NEAR(steps_per_mm(d, 63.5), 160.4, 0.05);  // the "about 160 steps/mm"
  const RobotModel model = make_model();
  EXPECT_NEAR(model.steps_per_mm(0), 32000.0 / (kPi * 69.5), 1e-12);
}

TEST(Drives, StepsAreAbsoluteSoRepeatedMovesNeverDrift) {
  const RobotModel model = make_model();
  const Eigen::Vector2d target(333.3, 512.7);
  const MotorSteps first = model.steps_for_pose(target);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(100, 840), uy(100, 800);
  MotorSteps last{};
  for (int i = 0; i < 10000; ++i) last = model.steps_for_pose(Eigen::Vector2d(ux(rng), uy(rng)));
  (void)last;
  EXPECT_EQ(model.steps_for_pose(target), first);
  // Round trip steps -> lengths -> steps is exact on the step grid.
  EXPECT_EQ(model.steps_for_lengths(model.lengths_for_steps(first)), first);
}

TEST(Drives, DirectionAndZeroLengths) {
  Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  c.drives.direction = {1, -1, 1, -1};
  c.drives.length_at_zero_steps_mm = std::array<double, 4>{600, 600, 700, 700};
  const RobotModel model = *RobotModel::create(c.robot, c.drives);
  const CableLengths l = model.lengths_mm(model.home_mm());
  const MotorSteps s = model.steps_for_lengths(l);
  EXPECT_EQ(s[0], std::llround((l[0] - 600) * model.steps_per_mm(0)));
  EXPECT_EQ(s[1], std::llround(-(l[1] - 600) * model.steps_per_mm(1)));
  EXPECT_NEAR(model.lengths_for_steps(s)[1], l[1], 1.0 / model.steps_per_mm(1));
}

TEST(Kinematics, ForwardNeverThrowsOnBadInput) {
  const RobotModel model = make_model();
  CableLengths l = CableLengths::Constant(std::nan(""));
  EXPECT_FALSE(model.forward(l).converged);
  l = CableLengths::Constant(1e9);
  const ForwardResult f = model.forward(l);
  EXPECT_GT(f.residual_max_mm, 1.0);
  EXPECT_LE(f.iterations, 50);
  l = CableLengths::Zero();
  EXPECT_GT(model.forward(l).residual_max_mm, 1.0);
}

}  // namespace
}  // namespace cdpr
