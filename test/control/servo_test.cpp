// Homing and the visual path correction against a simulated plant: a robot whose true geometry
// differs from the model, seen by a noisy camera with latency.
#include <gtest/gtest.h>

#include <cstdio>

#include <cmath>
#include <random>

#include "cdpr/config/config.hpp"
#include "cdpr/control/homing.hpp"
#include "cdpr/control/visual_servo.hpp"
#include "cdpr/core/units.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::control {
namespace {

// Commanded pose -> steps through the nominal model -> true pose through the true geometry.
struct Plant {
  RobotModel nominal;
  RobotModel truth;
  Eigen::Vector2d pose_for_command(const Eigen::Vector2d& cmd) const {
    const MotorSteps s = nominal.steps_for_pose(cmd);
    return truth.forward(truth.lengths_for_steps(s), cmd).pose_mm;
  }
};

Plant make_plant(double diameter_error, double anchor_error_mm) {
  Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  RobotModel nominal = *RobotModel::create(c.robot, c.drives);
  Config t = c;
  for (int i = 0; i < 4; ++i) (*t.drives.effective_diameter_mm)[i] *= 1.0 + diameter_error * (i % 2 ? 1 : -0.5);
  t.robot.anchors_mm[1] += Eigen::Vector2d(anchor_error_mm, -0.5 * anchor_error_mm);
  t.robot.anchors_mm[2] += Eigen::Vector2d(-0.3 * anchor_error_mm, anchor_error_mm);
  // Same zero lengths as the model believes: the board was powered up at the nominal home.
  t.drives.length_at_zero_steps_mm = std::array<double, 4>{};
  for (int i = 0; i < 4; ++i) (*t.drives.length_at_zero_steps_mm)[i] = nominal.length_at_zero_steps_mm()[i];
  return Plant{nominal, *RobotModel::create(t.robot, t.drives)};
}

TEST(Homing, ReachesTheToleranceInFewIterationsDespiteAWrongModel) {
  const Plant plant = make_plant(0.02, 8.0);
  ServoConfig cfg;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (const Eigen::Vector2d& target : {Eigen::Vector2d(470, 450), Eigen::Vector2d(250, 300), Eigen::Vector2d(700, 700)}) {
    Homing h(cfg, target, target);
    int guard = 0;
    while (h.state() == HomingState::moving && guard++ < 20) {
      const Eigen::Vector2d truth = plant.pose_for_command(h.command_mm());
      h.update(truth + Eigen::Vector2d(noise(rng), noise(rng)), 0.02);
    }
    ASSERT_EQ(h.state(), HomingState::done) << h.failure();
    EXPECT_LE(h.iterations(), 5);
    EXPECT_GT(h.iteration(0).error_mm, 1.0);  // the model really is wrong
    const Eigen::Vector2d final_truth = plant.pose_for_command(h.command_mm());
    EXPECT_LT((final_truth - target).norm(), 0.15);
  }
}

TEST(Homing, LearnedMapBeatsThePapersPlainIteration) {
  // A strongly scaled robot: the plain "command += error" converges linearly.
  ServoConfig cfg;
  cfg.homing_tolerance_mm = 0.01;
  cfg.max_correction_mm = 100;
  cfg.homing_max_iterations = 30;
  auto plant = [](const Eigen::Vector2d& c) { return Eigen::Vector2d(470 + 0.7 * (c.x() - 470), 450 + 1.25 * (c.y() - 450)); };
  const Eigen::Vector2d target(520, 380);
  Homing h(cfg, target, target);
  while (h.state() == HomingState::moving) h.update(plant(h.command_mm()), 1e-4);
  ASSERT_EQ(h.state(), HomingState::done);
  int plain = 0;
  Eigen::Vector2d cmd = target;
  for (; plain < 30; ++plain) {
    const Eigen::Vector2d m = plant(cmd);
    if ((target - m).norm() <= cfg.homing_tolerance_mm) break;
    cmd += target - m;
  }
  EXPECT_LT(h.iterations(), plain + 1);
  EXPECT_LE(h.iterations(), 6);
}

TEST(Homing, FailsCleanly) {
  ServoConfig cfg;
  cfg.homing_max_iterations = 3;
  Homing never(cfg, Eigen::Vector2d(470, 450), Eigen::Vector2d(470, 450));
  for (int i = 0; i < 5; ++i) never.update(Eigen::Vector2d(471, 450), 0.01);  // the robot never moves
  EXPECT_EQ(never.state(), HomingState::failed);
  EXPECT_EQ(never.iterations(), 3);
  EXPECT_FALSE(never.failure().empty());
  Homing far(cfg, Eigen::Vector2d(470, 450), Eigen::Vector2d(470, 450));
  EXPECT_EQ(far.update(Eigen::Vector2d(570, 450), 0.01), HomingState::failed);
  Homing nan(cfg, Eigen::Vector2d(470, 450), Eigen::Vector2d(470, 450));
  EXPECT_EQ(nan.update(Eigen::Vector2d(std::nan(""), 450), 0.01), HomingState::failed);
}

// A 100 mm circle at 30 fps with 60 ms camera latency: the corrected path error (distance to the
// circle) falls well below the open-loop error of the wrong model.
TEST(VisualServo, CorrectsAPathWithLatencyCompensation) {
  const Plant plant = make_plant(0.015, 6.0);
  ServoConfig cfg;
  VisualServo servo(cfg);
  servo.reset(0.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.03);
  const double dt = 0.002, period = 10.0, latency = 0.06, frame_dt = 1.0 / 30;
  const Eigen::Vector2d center(470, 450);
  auto planned_at = [&](double t) {
    const double a = 2 * kPi * t / period;
    return Eigen::Vector2d(center + 50.0 * Eigen::Vector2d(std::cos(a), std::sin(a)));
  };
  struct Frame { double t; Eigen::Vector2d m; };
  std::vector<Frame> in_flight;
  double next_frame = 0, open_max = 0, closed_sq = 0;
  int closed_n = 0;
  for (double t = 0; t < 2 * period; t += dt) {
    const Eigen::Vector2d planned = planned_at(t);
    const Eigen::Vector2d cmd = servo.command_for(planned);
    servo.record(t, planned, cmd);
    const Eigen::Vector2d actual = plant.pose_for_command(cmd);
    if (t >= next_frame) {
      in_flight.push_back({t, actual + Eigen::Vector2d(noise(rng), noise(rng))});
      next_frame += frame_dt;
    }
    while (!in_flight.empty() && in_flight.front().t + latency <= t) {
      servo.on_measurement(in_flight.front().t, in_flight.front().m, t);
      in_flight.erase(in_flight.begin());
    }
    // Path error: distance to the circle (while moving, the servo corrects across the path;
    // along it, bias and timing cannot be told apart).
    auto off_circle = [&](const Eigen::Vector2d& p) { return std::abs((p - center).norm() - 50.0); };
    open_max = std::max(open_max, off_circle(plant.pose_for_command(planned)));
    if (t > period) {  // second lap: converged
      closed_sq += off_circle(actual) * off_circle(actual);
      ++closed_n;
    }
  }
  const double closed_rms = std::sqrt(closed_sq / closed_n);
  EXPECT_GT(open_max, 1.0);
  EXPECT_LT(closed_rms, 0.3);
  EXPECT_LT(closed_rms, open_max / 5);
  EXPECT_FALSE(servo.saturated());
  EXPECT_GT(servo.stats().applied, 500u);
}

TEST(VisualServo, IgnoresOutliersAndReportsLoss) {
  ServoConfig cfg;
  VisualServo servo(cfg);
  servo.reset(0.0);
  for (int i = 0; i <= 100; ++i) servo.record(i * 0.01, Eigen::Vector2d(470, 450), Eigen::Vector2d(470, 450));
  EXPECT_EQ(servo.on_measurement(0.5, Eigen::Vector2d(470.5, 450), 0.55), ServoVerdict::applied);
  const Eigen::Vector2d before = servo.estimate_mm();
  EXPECT_NEAR(before.x(), -0.5 * cfg.path_gain, 1e-12);
  EXPECT_EQ(servo.on_measurement(0.6, Eigen::Vector2d(520, 450), 0.65), ServoVerdict::outlier);
  EXPECT_EQ(servo.estimate_mm(), before);  // held, not chased
  EXPECT_EQ(servo.on_measurement(-5.0, Eigen::Vector2d(470, 450), 0.7), ServoVerdict::too_old);
  EXPECT_FALSE(servo.lost(0.55 + cfg.lost_timeout_s - 0.01));
  EXPECT_TRUE(servo.lost(0.55 + cfg.lost_timeout_s + 0.01));
}

TEST(VisualServo, SaturatesInsteadOfChasingABadModel) {
  ServoConfig cfg;
  cfg.max_correction_mm = 2.0;
  cfg.path_gain = 1.0;
  VisualServo servo(cfg);
  servo.reset(0.0);
  Eigen::Vector2d corr = Eigen::Vector2d::Zero();
  for (int i = 0; i < 50; ++i) {
    const double t = i * 0.01;
    const Eigen::Vector2d planned(470, 450);
    servo.record(t, planned, servo.command_for(planned));
    // The robot sits 8 mm off whatever it is told (a model far off).
    servo.on_measurement(t, servo.command_for(planned) + Eigen::Vector2d(8, 0), t);
    corr = servo.correction_mm();
  }
  EXPECT_TRUE(servo.saturated());
  EXPECT_NEAR(servo.estimate_mm().norm(), 2.0, 1e-9);
  EXPECT_LE(corr.norm(), 2.0 + 1e-9);  // the applied correction follows it, never beyond
}

}  // namespace
}  // namespace cdpr::control
