// The templated cable length used by Ceres must be the robot model's, for doubles and for Jets.
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <random>

#include "cdpr/calib/cable_model.hpp"
#include "cdpr/core/units.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "calib_support.hpp"

namespace cdpr::calib {
namespace {

RobotModel model_with_radius(double radius_mm, bool offsets) {
  Config cfg = test::nominal_config();
  cfg.robot.pulley_radius_mm = radius_mm;
  if (offsets) {
    cfg.robot.platform_offsets_mm = {Eigen::Vector2d(-40, -40), Eigen::Vector2d(40, -40), Eigen::Vector2d(40, 40),
                                     Eigen::Vector2d(-40, 40)};
  }
  cfg.robot.pulley_inlet_deg = {180.0, 0.0, 90.0, -90.0};  // lower pulleys fed from below/above
  return *RobotModel::create(cfg.robot, cfg.drives);
}

double template_length(const RobotModel& m, int i, const Eigen::Vector2d& q) {
  const RobotConfig& r = m.robot();
  const double a = deg_to_rad(r.pulley_inlet_deg[i]);
  return cable_length_mm(r.anchors_mm[i].x(), r.anchors_mm[i].y(), r.pulley_radius_mm, std::cos(a), std::sin(a),
                         q.x() + r.platform_offsets_mm[i].x(), q.y() + r.platform_offsets_mm[i].y());
}

TEST(CableModel, PointModelAgreesExactlyWithRobotModel) {
  const RobotModel m = model_with_radius(0.0, true);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> x(80, 860), y(80, 820);
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector2d q(x(rng), y(rng));
    for (int i = 0; i < kCables; ++i) EXPECT_EQ(template_length(m, i, q), m.lengths_mm(q)[i]);
  }
}

TEST(CableModel, PulleyModelAgreesWithRobotModel) {
  for (double radius : {5.0, 30.0, 60.0}) {
    const RobotModel m = model_with_radius(radius, false);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> x(80, 860), y(80, 820);
    for (int k = 0; k < 500; ++k) {
      const Eigen::Vector2d q(x(rng), y(rng));
      for (int i = 0; i < kCables; ++i) EXPECT_NEAR(template_length(m, i, q), m.lengths_mm(q)[i], 1e-9);
    }
  }
}

TEST(CableModel, JetDerivativeIsTheModelsGradient) {
  for (double radius : {0.0, 30.0}) {
    const RobotModel m = model_with_radius(radius, false);
    using Jet = ceres::Jet<double, 2>;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> x(80, 860), y(80, 820);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector2d q(x(rng), y(rng));
      for (int i = 0; i < kCables; ++i) {
        const auto& r = m.robot();
        const double a = deg_to_rad(r.pulley_inlet_deg[i]);
        const Jet l = cable_length_mm(Jet(r.anchors_mm[i].x()), Jet(r.anchors_mm[i].y()), Jet(r.pulley_radius_mm),
                                      std::cos(a), std::sin(a), Jet(q.x(), 0), Jet(q.y(), 1));
        EXPECT_NEAR(l.a, m.lengths_mm(q)[i], 1e-9);
        EXPECT_NEAR(l.v[0], m.jacobian(q)(i, 0), 1e-9);
        EXPECT_NEAR(l.v[1], m.jacobian(q)(i, 1), 1e-9);
      }
    }
  }
}

TEST(CableModel, LengthFromStepsIsTheModelsConversion) {
  const RobotModel m = model_with_radius(0.0, false);
  const DrivesConfig& d = m.drives();
  const double per_rev = static_cast<double>(d.full_steps_per_rev) * d.microsteps * d.gear_ratio;
  for (std::int64_t s : {-250000LL, -1LL, 0LL, 7LL, 123456LL}) {
    const MotorSteps steps{s, -s, 2 * s, s / 3};
    const CableLengths l = m.lengths_for_steps(steps);
    for (int i = 0; i < kCables; ++i) {
      const double t = cable_length_from_steps_mm(m.length_at_zero_steps_mm()[i], (*d.effective_diameter_mm)[i],
                                                  static_cast<double>(steps[i]), d.direction[i], per_rev);
      EXPECT_NEAR(t, l[i], 1e-9);
    }
  }
}

}  // namespace
}  // namespace cdpr::calib
