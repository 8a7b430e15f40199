// Geometry calibration against the simulator's plant (sim/sim_robot.hpp: one-sided spring
// cables, pose = force balance under gravity) on config/sim.yaml, commanded through the nominal
// model that is millimetres off: the cable model `spring` with hanging samples (lower cables
// paid out, known slack) recovers the truth; the rigid model on the same rows cannot.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/sim/sim_robot.hpp"

namespace cdpr::calib {
namespace {

// Per planned pose: hanging (lower cables paid out `pay_mm`, known slack) and pulled (lower
// cables wound in `pull_mm`, states unknown); camera = true pose + N(0, 0.017) (5 frames of 0.03).
std::vector<CalibrationSample> sim_samples(const sim::SimRobot& sim, const Config& cfg, double pay_mm, double pull_mm,
                                           bool hanging, std::uint32_t seed) {
  const RobotModel& m = sim.nominal();
  auto poses = plan_calibration_poses(m, cfg.calibration, 30, false);
  EXPECT_TRUE(poses.has_value());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.017);
  std::vector<CalibrationSample> out;
  auto add = [&](const Eigen::Vector2d& p, double lower_delta_mm, std::array<CableState, kCables> st) {
    CableLengths l = m.lengths_mm(p);
    l[2] += lower_delta_mm;
    l[3] += lower_delta_mm;
    CalibrationSample s;
    s.steps = m.steps_for_lengths(l);
    s.camera_mm = sim.pose_for_steps(s.steps, p).pose_mm + Eigen::Vector2d(noise(rng), noise(rng));
    s.camera_sigma_mm = Eigen::Vector2d::Constant(0.017);
    s.cable_state = st;
    out.push_back(s);
  };
  for (const auto& p : *poses) {
    if (hanging) add(p, pay_mm, {CableState::taut, CableState::taut, CableState::slack, CableState::slack});
    add(p, -pull_mm, {});
  }
  return out;
}

double worst_landing_mm(const sim::SimRobot& sim, const RobotModel& model) {
  double worst = 0;
  for (double x = 200; x <= 740; x += 90) {
    for (double y = 200; y <= 700; y += 100) {
      const Eigen::Vector2d p(x, y);
      worst = std::max(worst, (sim.pose_for_steps(model.steps_for_pose(p), p).pose_mm - p).norm());
    }
  }
  return worst;
}

TEST(GeometrySpring, HangingSamplesRecoverTheSimulatedTruth) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  ASSERT_EQ(cfg.calibration.cable_model, "spring");
  const sim::SimRobot sim = *sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  for (std::uint32_t seed : {1u, 2u}) {
    const auto samples = sim_samples(sim, cfg, 20, 5, true, seed);
    auto fit = calibrate_geometry(sim.nominal().robot(), sim.nominal().drives(), cfg.calibration, samples);
    ASSERT_TRUE(fit.has_value()) << fit.error().message;
    EXPECT_TRUE(fit->usable) << fit->message;
    double anchor = 0;
    for (std::size_t i = 0; i < kCables; ++i) {
      anchor = std::max(anchor, (fit->robot.anchors_mm[i] - sim.truth().robot().anchors_mm[i]).norm());
    }
    const double land = worst_landing_mm(sim, *RobotModel::create(fit->robot, fit->drives));
    std::printf("[ measured ] spring, seed %u: %s; worst anchor error %.3f mm, worst landing %.3f mm (nominal %.3f)\n",
                seed, fit->message.c_str(), anchor, land, worst_landing_mm(sim, sim.nominal()));
    EXPECT_LT(anchor, 0.5);
    EXPECT_LT(land, 0.15);
  }
}

TEST(GeometrySpring, TheRigidModelOnTheSameRowsIsMillimetresOff) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  const sim::SimRobot sim = *sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  CalibrationConfig rigid = cfg.calibration;
  rigid.cable_model = "rigid";
  rigid.cable_sigma_mm = 0.05;
  auto fit = calibrate_geometry(sim.nominal().robot(), sim.nominal().drives(), rigid, sim_samples(sim, cfg, 20, 5, true, 1));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const double land = worst_landing_mm(sim, *RobotModel::create(fit->robot, fit->drives));
  std::printf("[ measured ] rigid on the same rows: %s; worst landing %.3f mm\n", fit->message.c_str(), land);
  EXPECT_GT(land, 1.0);
}

TEST(GeometrySpring, WithoutHangingSamplesTheHingeStallsOrTheLowerCablesAreUnseen) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  const sim::SimRobot sim = *sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  // Only the model's own lengths: started millimetres off, the hinge calls taut cables slack and
  // has no gradient to bring them back (measured: lower cables slack everywhere, rank deficient).
  auto plain = calibrate_geometry(sim.nominal().robot(), sim.nominal().drives(), cfg.calibration,
                                  sim_samples(sim, cfg, 20, 0, false, 1));
  ASSERT_TRUE(plain.has_value());
  EXPECT_GT(worst_landing_mm(sim, *RobotModel::create(plain->robot, plain->drives)), 0.3) << plain->message;
  // Only hanging samples: the lower cables are never seen, and the result says so.
  auto only = sim_samples(sim, cfg, 20, 0, true, 1);
  std::vector<CalibrationSample> hanging;
  for (std::size_t i = 0; i < only.size(); i += 2) hanging.push_back(only[i]);
  auto fit = calibrate_geometry(sim.nominal().robot(), sim.nominal().drives(), cfg.calibration, hanging);
  ASSERT_TRUE(fit.has_value());
  EXPECT_FALSE(fit->usable);
  EXPECT_NE(fit->message.find("rank deficient"), std::string::npos) << fit->message;
  EXPECT_NE(fit->message.find("anchors_mm[2]"), std::string::npos) << fit->message;
}

TEST(GeometrySpring, NeedsTheCamera) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  const sim::SimRobot sim = *sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  CalibrationConfig steps_only = cfg.calibration;
  steps_only.mode = "steps_only";
  auto r = calibrate_geometry(sim.nominal().robot(), sim.nominal().drives(), steps_only,
                              sim_samples(sim, cfg, 20, 5, true, 1));
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("spring"), std::string::npos);
}

}  // namespace
}  // namespace cdpr::calib
