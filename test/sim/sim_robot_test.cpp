// The simulated robot: a hidden true geometry turns motor steps into the true pose; consistent
// lengths give the FK pose (sagging by F/k), paying a cable out too far makes it slack.
#include <gtest/gtest.h>

#include <fstream>

#include "cdpr/config/config.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "support/temp_dir.hpp"

namespace cdpr {
namespace {

const char* kBase = R"(robot:
  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]
  external_force_N: [0, 0]
)";

TEST(SimRobot, WithoutErrorsTheTruePoseIsTheNominalOne) {
  const Config cfg = parse_config(kBase, "t.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim);
  const Eigen::Vector2d target(520.0, 380.0);
  const MotorSteps steps = sim->nominal().steps_for_pose(target);
  const sim::SimRobotPose p = sim->pose_for_steps(steps);
  EXPECT_TRUE(p.supported);
  EXPECT_NEAR((p.pose_mm - target).norm(), 0.0, 0.02);  // within a step's worth
}

TEST(SimRobot, HiddenGeometryMovesThePoseAwayFromTheNominal) {
  const Config cfg = parse_config(std::string(kBase) + R"(sim:
  true_geometry:
    anchor_offsets_mm: [[2, -1], [-3, 2], [1, 3], [-2, -2]]
    effective_diameter_mm: [70.2, 68.9, 69.9, 70.4]
    zero_length_error_mm: [0.5, -0.4, 0.3, -0.2]
)", "t.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim);
  EXPECT_NEAR(sim->truth().robot().anchors_mm[1].x(), 937.0, 1e-12);
  EXPECT_NE(sim->truth().steps_per_mm(0), sim->nominal().steps_per_mm(0));
  const Eigen::Vector2d target(400.0, 600.0);
  const MotorSteps steps = sim->nominal().steps_for_pose(target);
  const sim::SimRobotPose p = sim->pose_for_steps(steps);
  const double err = (p.pose_mm - target).norm();
  EXPECT_GT(err, 0.5);   // the nominal model is wrong by millimetres ...
  EXPECT_LT(err, 30.0);  // ... not by a different robot
  // Paid-out lengths follow the true drums.
  const CableLengths paid = sim->paid_out_mm(steps);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(paid[i], sim->truth().length_at_zero_steps_mm()[i] +
                             static_cast<double>(steps[static_cast<std::size_t>(i)]) / sim->truth().steps_per_mm(i),
                1e-9);
  }
}

TEST(SimRobot, GravitySagsByForceOverStiffness) {
  const Config cfg = parse_config(R"(robot:
  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]
  external_force_N: [0, 10]
sim:
  true_geometry: {cable_stiffness_N_per_mm: 100}
)", "t.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim);
  const Eigen::Vector2d target(470.0, 450.0);
  const sim::SimRobotPose p = sim->pose_for_steps(sim->nominal().steps_for_pose(target));
  EXPECT_TRUE(p.supported);
  EXPECT_GT(p.pose_mm.y(), target.y());         // pulled down
  EXPECT_LT(p.pose_mm.y() - target.y(), 0.5);   // by about F/k spread over the cables
  EXPECT_NEAR(p.pose_mm.x(), target.x(), 0.05);
}

TEST(SimRobot, CablePaidOutTooFarGoesSlack) {
  const Config cfg = parse_config(kBase, "t.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim);
  const Eigen::Vector2d target(470.0, 450.0);
  MotorSteps steps = sim->nominal().steps_for_pose(target);
  steps[2] += static_cast<std::int64_t>(5.0 * sim->nominal().steps_per_mm(2));  // 5 mm extra on cable 3
  const sim::SimRobotPose p = sim->pose_for_steps(steps);
  EXPECT_GT(p.slack_mm[2], 1.0);
  EXPECT_EQ(p.tension_N[2], 0.0);
  EXPECT_LE(p.taut_cables, 3);
  EXPECT_NEAR((p.pose_mm - target).norm(), 0.0, 0.05);  // the other three still place the platform
}

TEST(SimRobot, SimConfigFileGivesADifferentTrueGeometry) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim);
  double max_offset = 0;
  for (int i = 0; i < 4; ++i) {
    max_offset = std::max(max_offset, (sim->truth().robot().anchors_mm[i] - sim->nominal().robot().anchors_mm[i]).norm());
    const double ratio = sim->truth().steps_per_mm(i) / sim->nominal().steps_per_mm(i);
    EXPECT_GT(std::abs(ratio - 1.0), 0.005);  // diameters off by about 1-2 %
    EXPECT_LT(std::abs(ratio - 1.0), 0.03);
  }
  EXPECT_GT(max_offset, 1.0);
  EXPECT_LT(max_offset, 10.0);
}

// A daemon restarted with the calibration it found keeps the same simulated robot: the hidden
// truth is defined on the config file's own robot:/drives:, never on a calibration's estimate
// of it (which once moved the simulated robot 2-4 mm and showed as a model error at rest).
TEST(SimRobot, ACalibrationFileDoesNotMoveTheSimulatedRobot) {
  const std::string sim_section = R"(sim:
  true_geometry:
    anchor_offsets_mm: [[2, -1], [-3, 2], [1, 3], [-2, -2]]
    effective_diameter_mm: [70.2, 68.9, 69.9, 70.4]
    zero_length_error_mm: [0.5, -0.4, 0.3, -0.2]
)";
  const Config plain = parse_config(std::string(kBase) + sim_section, "t.yaml");
  auto reference = sim::SimRobot::create(plain.robot, plain.drives, plain.sim);
  ASSERT_TRUE(reference);
  // The calibration a perfect fit would write: the hidden truth itself.
  const RobotModel& truth = reference->truth();
  test::TempDir dir("cdpr_sim_calib_");
  ASSERT_FALSE(dir.path().empty());
  {
    std::ofstream f(dir / "cal.yaml");
    f.precision(17);
    f << "robot:\n  anchors_mm: [";
    for (int i = 0; i < 4; ++i) {
      f << (i ? ", " : "") << "[" << truth.robot().anchors_mm[i].x() << ", " << truth.robot().anchors_mm[i].y() << "]";
    }
    f << "]\ndrives:\n  effective_diameter_mm: [70.2, 68.9, 69.9, 70.4]\n  length_at_zero_steps_mm: [";
    for (int i = 0; i < 4; ++i) f << (i ? ", " : "") << truth.length_at_zero_steps_mm()[i];
    f << "]\n";
  }
  const Config calibrated = parse_config(std::string(kBase) + sim_section + "calibration_file: cal.yaml\n", "t.yaml",
                                         dir.path().string());
  auto sim = sim::SimRobot::create(sim_nominal_robot(calibrated), sim_nominal_drives(calibrated), calibrated.sim);
  ASSERT_TRUE(sim);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR((sim->truth().robot().anchors_mm[i] - truth.robot().anchors_mm[i]).norm(), 0.0, 1e-9);
    EXPECT_NEAR(sim->truth().length_at_zero_steps_mm()[i], truth.length_at_zero_steps_mm()[i], 1e-9);
  }
  // The calibrated model then sees the simulated robot where it is.
  auto model = RobotModel::create(calibrated.robot, calibrated.drives);
  ASSERT_TRUE(model);
  for (const Eigen::Vector2d& target : {Eigen::Vector2d(470, 450), Eigen::Vector2d(300, 650)}) {
    const MotorSteps steps = model->steps_for_pose(target);
    EXPECT_LT((sim->pose_for_steps(steps).pose_mm - target).norm(), 0.02);
  }
}

// sim.faults change the true robot at their times: a slip and an anchor at once, a drum from
// then on, a creep linearly over its duration; before them the robot is the fault-free one.
TEST(SimRobot, FaultsChangeTheTrueRobotAtTheirTimes) {
  const Config cfg = parse_config(std::string(kBase) + R"(sim:
  faults:
    - {kind: slip, cable: 2, mm: 0.5, at_s: 100}
    - {kind: anchor, anchor: 3, mm: [1, -0.5], at_s: 200}
    - {kind: drum, cable: 0, percent: 0.3, at_s: 300}
    - {kind: creep, cable: 1, mm: 1.0, at_s: 400, duration_s: 1200}
)", "t.yaml");
  ASSERT_EQ(cfg.sim.faults.size(), 4u);
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim) << sim.error().message;
  const RobotModel& base = sim->truth();
  const MotorSteps steps = sim->nominal().steps_for_pose(Eigen::Vector2d(380, 520));
  const CableLengths before = sim->paid_out_mm(steps, 99.9);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(before[i], base.lengths_for_steps(steps)[i], 1e-9);
  EXPECT_NEAR(sim->paid_out_mm(steps, 100.0)[2] - before[2], 0.5, 1e-9);
  EXPECT_NEAR((sim->truth_at(250).robot().anchors_mm[3] - base.robot().anchors_mm[3] - Eigen::Vector2d(1, -0.5)).norm(), 0, 1e-9);
  EXPECT_NEAR((*sim->truth_at(350).drives().effective_diameter_mm)[0] / (*base.drives().effective_diameter_mm)[0], 1.003, 1e-12);
  EXPECT_NEAR(sim->paid_out_mm(steps, 1000.0)[1] - sim->paid_out_mm(steps, 399.0)[1], 0.5, 1e-9);  // half way
  EXPECT_NEAR(sim->paid_out_mm(steps, 5000.0)[1] - sim->paid_out_mm(steps, 399.0)[1], 1.0, 1e-9);  // done
  // The pose follows: a lower cable paid out 0.5 mm further goes slack, and the platform hangs a
  // little lower on the other three.
  const Eigen::Vector2d p50 = sim->pose_for_steps(steps, base.home_mm(), 50).pose_mm;
  const Eigen::Vector2d p150 = sim->pose_for_steps(steps, base.home_mm(), 150).pose_mm;
  EXPECT_GT((p150 - p50).norm(), 0.02);
  EXPECT_LT((p150 - p50).norm(), 0.5);
  EXPECT_EQ(sim->pose_for_steps(steps, base.home_mm(), 50).pose_mm, sim->pose_for_steps(steps).pose_mm);
}

// A camera fault is the renderer's (SimCameraSource): the robot stays where it is.
TEST(SimRobot, ACameraFaultLeavesTheRobotAlone) {
  const Config cfg = parse_config(std::string(kBase) + "sim:\n  faults:\n    - {kind: camera, px: [3, -2], at_s: 10}\n", "t.yaml");
  ASSERT_EQ(cfg.sim.faults.size(), 1u);
  EXPECT_EQ(cfg.sim.faults[0].kind, SimFault::Kind::camera);
  EXPECT_EQ(cfg.sim.faults[0].amount, Eigen::Vector2d(3, -2));
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim) << sim.error().message;
  const MotorSteps steps = sim->nominal().steps_for_pose(Eigen::Vector2d(380, 520));
  EXPECT_EQ(sim->pose_for_steps(steps, sim->truth().home_mm(), 5).pose_mm,
            sim->pose_for_steps(steps, sim->truth().home_mm(), 50).pose_mm);
}

TEST(SimRobot, ABadFaultIsAConfigError) {
  for (const char* bad : {"    - {kind: snap, cable: 2, mm: 0.5, at_s: 1}\n", "    - {kind: slip, cable: 4, mm: 0.5, at_s: 1}\n",
                          "    - {kind: creep, cable: 1, mm: 1, at_s: 1}\n", "    - {kind: anchor, anchor: 0, mm: 1, at_s: 1}\n",
                          "    - {kind: camera, px: 3, at_s: 1}\n", "    - {kind: camera, px: [3, 200], at_s: 1}\n",
                          "    - {kind: camera, cable: 1, px: [3, 0], at_s: 1}\n"}) {
    try {
      (void)parse_config(std::string(kBase) + "sim:\n  faults:\n" + bad, "t.yaml");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("sim.faults[0]"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace cdpr
