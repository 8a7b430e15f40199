// Calibration in the loop against the simulator's real plant (sim/sim_robot.hpp: one-sided
// spring cables, pose = force balance, slack cables carry nothing) on config/sim.yaml.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>

#include <chrono>
#include <deque>

#include "board_double.hpp"
#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/samples.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/runtime/controller_worker.hpp"
#include "cdpr/sim/sim_robot.hpp"

namespace cdpr::control {
namespace {

struct Landing {
  double rms_mm = 0, max_mm = 0;
};

Landing landing(const sim::SimRobot& sim, const RobotModel& model, double lo_x, double hi_x, double lo_y, double hi_y) {
  Landing out;
  double sq = 0;
  int n = 0;
  for (double x = lo_x; x <= hi_x + 1e-9; x += (hi_x - lo_x) / 6) {
    for (double y = lo_y; y <= hi_y + 1e-9; y += (hi_y - lo_y) / 6) {
      const Eigen::Vector2d p(x, y);
      const double e = (sim.pose_for_steps(model.steps_for_pose(p), p).pose_mm - p).norm();
      sq += e * e;
      ++n;
      out.max_mm = std::max(out.max_mm, e);
    }
  }
  out.rms_mm = std::sqrt(sq / n);
  return out;
}

// The controller on config/sim.yaml against the simulator's plant: the board double executes
// the moves, the motors' steps go through SimRobot (true geometry, spring cables, gravity), and
// the camera sees the true pose with 0.03 mm noise, 50 ms latency, 30 fps.
struct SimRig {
  Config cfg;
  sim::SimRobot sim;
  double now = 0;
  test::BoardDouble board{&now};
  std::unique_ptr<Controller> ctl;
  // The daemon's worker, inline: a solve is done within the tick that asks for it, so the
  // simulated time does not depend on how long it takes.
  runtime::ControllerWorker worker{false};
  ControllerInput input;
  /// The board's $100-$103, written once from the nominal model (an applied calibration does
  /// not change them: the controller keeps commanding on this grid).
  std::array<double, 4> board_steps_per_mm{};
  test::CameraDouble cam;
  Eigen::Vector2d last_pose_mm;

  explicit SimRig(Config c, std::uint32_t seed = 11)
      : cfg(std::move(c)), sim(*sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim)), cam(seed), last_pose_mm(sim.nominal().home_mm()) {
    ctl = std::make_unique<Controller>(controller_options(cfg), sim.nominal(), board, "", samples_csv());
    for (int k = 0; k < 4; ++k) board_steps_per_mm[static_cast<std::size_t>(k)] = sim.nominal().steps_per_mm(k);
  }
  // One file per test and process: ctest runs these tests in parallel, and a shared name let one
  // test's offline fit read another's samples.
  static std::string samples_csv() {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    return testing::TempDir() + "/controller_sim_plant_" + (info ? info->name() : "none") + "_" +
           std::to_string(::getpid()) + "_samples.csv";
  }
  MotorSteps motor_steps() const {
    MotorSteps s{};
    for (std::size_t k = 0; k < 4; ++k) s[k] = std::llround(board.snap_.reported_axis_mm[k] * board_steps_per_mm[k]);
    return s;
  }
  Eigen::Vector2d true_pose() {
    last_pose_mm = sim.pose_for_steps(motor_steps(), last_pose_mm).pose_mm;
    return last_pose_mm;
  }
  void step() {
    now += 0.002;
    const EffectorMeasurement& m = cam.step(now, [this] { return true_pose(); });
    input.now_s = now;
    input.latest = m;
    (void)runtime::tick_controller(*ctl, worker, input);
  }
  bool run_until_finished(std::int64_t id, double max_sim_s = 600) {
    const double end = now + max_sim_s;
    while (now < end && ctl->status().finished_id != id) step();
    return ctl->status().finished_id == id;
  }
  CommandAck send(std::int64_t id, std::string_view name, std::vector<double> args = {}) {
    auto c = parse_command(id, name, args, "");
    EXPECT_TRUE(c.has_value()) << (c ? "" : c.error().message);
    return ctl->submit(*c, now);
  }
};

// Landing error of a circle commanded open loop through `model` (every 2 degrees).
Landing circle_landing(const sim::SimRobot& sim, const RobotModel& model, const Eigen::Vector2d& c, double r) {
  Landing out;
  double sq = 0;
  int n = 0;
  for (int a = 0; a < 180; ++a) {
    const double t = a * 2.0 * 3.14159265358979 / 180;
    const Eigen::Vector2d p = c + r * Eigen::Vector2d(std::cos(t), std::sin(t));
    const double e = (sim.pose_for_steps(model.steps_for_pose(p), p).pose_mm - p).norm();
    sq += e * e;
    ++n;
    out.max_mm = std::max(out.max_mm, e);
  }
  out.rms_mm = std::sqrt(sq / n);
  return out;
}

// How far a fit is from the simulator's hidden true geometry.
struct TruthErrors {
  double anchor_mm = INFINITY;  ///< largest anchor distance
  double drum_mm = INFINITY;    ///< largest winding diameter difference
};

TruthErrors truth_errors(const sim::SimRobot& sim, const std::optional<calib::GeometryCalibration>& fit) {
  TruthErrors out;
  if (!fit || !fit->drives.effective_diameter_mm) return out;
  out.anchor_mm = out.drum_mm = 0;
  const RobotModel& t = sim.truth();
  for (std::size_t i = 0; i < 4; ++i) {
    out.anchor_mm = std::max(out.anchor_mm, (fit->robot.anchors_mm[i] - t.robot().anchors_mm[i]).norm());
    out.drum_mm = std::max(out.drum_mm, std::abs((*fit->drives.effective_diameter_mm)[i] -
                                                 (*t.drives().effective_diameter_mm)[i]));
  }
  return out;
}

struct InLoopResult {
  bool ok = false;
  bool applied = false;
  Landing nominal, calibrated, circle_nominal, circle_calibrated;
  Landing fitted;  ///< landing through the last fit even when it was not applied
  int homing_iterations = 0;
  double homing_error_mm = 0;
  double wall_s = 0;
  TruthErrors truth;      ///< the fit against the simulator's hidden geometry
  double calibrate_s = 0;  ///< simulated time the calibrate command took
  CalibrationTiming timing;  ///< where that time went
};

InLoopResult calibrate_in_loop(const Config& cfg, std::uint32_t seed, bool expect_applied = true, int poses = 0) {
  InLoopResult out;
  const auto wall0 = std::chrono::steady_clock::now();
  SimRig rig(cfg, seed);
  for (int i = 0; i < 50; ++i) rig.step();  // camera warms up
  const double t0 = rig.now;
  EXPECT_TRUE((poses > 0 ? rig.send(1, "calibrate", {double(poses)}) : rig.send(1, "calibrate")).accepted);
  EXPECT_TRUE(rig.run_until_finished(1, 1200));
  out.calibrate_s = rig.now - t0;
  const ControllerStatus& s = rig.ctl->status();
  out.timing = s.calibration_timing;
  std::printf("[ measured ] calibrate took %s (simulated)\n", describe(out.timing).c_str());
  out.truth = truth_errors(rig.sim, rig.ctl->last_calibration());
  if (expect_applied) {
    EXPECT_TRUE(s.finished_ok) << s.finished_reason;
  }
  out.applied = s.finished_ok;
  if (rig.ctl->last_calibration()) std::printf("[ measured ] %s\n", rig.ctl->last_calibration()->message.c_str());
  // What the fit would have given, applied or not (the baseline's result is refused by its gates).
  const auto& fit = rig.ctl->last_calibration();
  const RobotModel fitted = fit ? RobotModel::create(fit->robot, fit->drives).value_or(rig.sim.nominal()) : rig.sim.nominal();
  out.fitted = landing(rig.sim, fitted, 200, 740, 200, 700);
  const RobotModel& model = rig.ctl->model();
  // The recorded samples CSV (with the cable states) gives the same fit offline, as
  // `cdpr calibrate geometry --samples` would.
  if (out.applied) {
    auto recorded = calib::read_samples_csv(SimRig::samples_csv());
    EXPECT_TRUE(recorded.has_value());
    if (recorded) {
      auto again = calib::calibrate_geometry(rig.sim.nominal().robot(), rig.sim.nominal().drives(), cfg.calibration,
                                             *recorded);
      EXPECT_TRUE(again.has_value() && again->usable);
      if (again && again->usable) {
        const Landing offline = landing(rig.sim, *RobotModel::create(again->robot, again->drives), 200, 740, 200, 700);
        EXPECT_LE(offline.max_mm, 0.3);
      }
    }
  }
  out.nominal = landing(rig.sim, rig.sim.nominal(), 200, 740, 200, 700);
  out.calibrated = landing(rig.sim, model, 200, 740, 200, 700);
  out.circle_nominal = circle_landing(rig.sim, rig.sim.nominal(), {470, 450}, 50);
  out.circle_calibrated = circle_landing(rig.sim, model, {470, 450}, 50);
  const CommandAck go = rig.send(2, "goto", {600, 600});  // away from home, then home
  EXPECT_TRUE(go.accepted) << go.reason << " mode " << to_string(s.mode) << " " << s.fault_reason;
  EXPECT_TRUE(rig.run_until_finished(2));
  EXPECT_TRUE(rig.send(3, "home").accepted);
  EXPECT_TRUE(rig.run_until_finished(3));
  if (expect_applied) {
    EXPECT_TRUE(s.finished_ok) << s.finished_reason;
  }
  out.homing_iterations = s.homing.iterations;
  out.homing_error_mm = (rig.true_pose() - rig.sim.nominal().home_mm()).norm();
  out.ok = s.finished_ok;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::printf("[ measured ] seed %u: landing over a 7x7 grid (x 200-740, y 200-700) RMS/max: nominal %.3f/%.3f mm, "
              "calibrated %.3f/%.3f mm; circle 470 450 50 open loop: nominal %.3f/%.3f, calibrated %.3f/%.3f mm; "
              "homing afterwards %d iterations, true error %.3f mm; wall %.1f s (fit %s, its landing %.3f/%.3f); "
              "calibrate took %.1f s (simulated), anchors within %.3f mm and drums within %.4f mm of the truth\n",
              seed, out.nominal.rms_mm, out.nominal.max_mm, out.calibrated.rms_mm, out.calibrated.max_mm,
              out.circle_nominal.rms_mm, out.circle_nominal.max_mm, out.circle_calibrated.rms_mm,
              out.circle_calibrated.max_mm, out.homing_iterations, out.homing_error_mm, out.wall_s,
              out.applied ? "applied" : "not applied", out.fitted.rms_mm, out.fitted.max_mm, out.calibrate_s,
              out.truth.anchor_mm, out.truth.drum_mm);
  return out;
}


Config sim_config() { return load_config(CDPR_SOURCE_DIR "/config/sim.yaml"); }

// Another hidden truth of the same size: anchors, diameters and zero lengths permuted and
// mirrored, so the slack and stretch fall on other cables at other poses.
Config other_truth(Config c) {
  auto& g = c.sim.true_geometry;
  g.anchor_offsets_mm = {Eigen::Vector2d(-3.5, 2.0), Eigen::Vector2d(2.0, 3.0), Eigen::Vector2d(-1.5, -4.0),
                         Eigen::Vector2d(3.0, -2.0)};
  g.effective_diameter_mm = {68.4, 70.7, 68.9, 70.5};
  g.zero_length_error_mm = {-0.5, 0.6, -0.3, 0.4};
  return c;
}

TEST(ControllerSimPlant, CalibrationInTheLoopMeetsTheIssueBounds) {
  const InLoopResult r = calibrate_in_loop(sim_config(), 11);
  EXPECT_TRUE(r.ok);
  EXPECT_GT(r.nominal.max_mm, 2.0);  // the problem is real
  EXPECT_LE(r.truth.anchor_mm, 0.3);
  EXPECT_LE(r.truth.drum_mm, 0.01);
  EXPECT_LE(r.calibrated.max_mm, 0.3);
  EXPECT_LE(r.circle_calibrated.max_mm, 0.3);
  EXPECT_LE(r.homing_iterations, 3);
  EXPECT_LE(r.homing_error_mm, 0.1);
  // One travel per pose and home, which arrives with the lower cables pulled (measured), then one
  // cable move into the hanging state (measured): no cable move back through the pose.
  const int poses = sim_config().servo.calibration_poses;
  EXPECT_EQ(r.timing.moves, poses + 1);
  EXPECT_EQ(r.timing.cable_moves, poses);
  EXPECT_EQ(r.timing.measurements, 2 * poses);
  EXPECT_NEAR(r.timing.total_s(), r.calibrate_s, 0.01);
}

TEST(ControllerSimPlant, AnotherTruthAndCameraSeedAreNotLucky) {
  const InLoopResult r = calibrate_in_loop(other_truth(sim_config()), 5);
  EXPECT_TRUE(r.ok);
  EXPECT_GT(r.nominal.max_mm, 2.0);
  EXPECT_LE(r.truth.anchor_mm, 0.3);
  EXPECT_LE(r.truth.drum_mm, 0.01);
  EXPECT_LE(r.calibrated.max_mm, 0.3);
  EXPECT_LE(r.circle_calibrated.max_mm, 0.3);
  EXPECT_LE(r.homing_iterations, 3);
}

// Fewer poses take less time; how close to the truth the fit stays with the count (two hidden
// truths, two camera seeds each). Printed, not asserted: the default count is asserted above.
TEST(ControllerSimPlant, AccuracyAgainstTheTruthByPoseCount) {
  for (int n : {12, 15, 20, 24, 30}) {
    TruthErrors worst{0, 0};
    double time_s = 0;
    for (const Config& c : {sim_config(), other_truth(sim_config())}) {
      for (std::uint32_t seed : {11u, 5u}) {
        const InLoopResult r = calibrate_in_loop(c, seed, false, n);
        worst.anchor_mm = std::max(worst.anchor_mm, r.applied ? r.truth.anchor_mm : INFINITY);
        worst.drum_mm = std::max(worst.drum_mm, r.applied ? r.truth.drum_mm : INFINITY);
        time_s = std::max(time_s, r.calibrate_s);
      }
    }
    std::printf("[ measured ] %d poses: worst anchor %.3f mm, worst drum %.4f mm from the truth, calibrate up to %.1f s (simulated)\n",
                n, worst.anchor_mm, worst.drum_mm, time_s);
  }
}

// The fit assumes 500 N/mm; the plant's cables are twice as stiff or 40 % softer. The stiffness
// only enters the force balance through the gravity stretch (F / k, 0.02 mm), so it matters little.
TEST(ControllerSimPlant, StiffnessTheFitAssumesNeedNotBeExact) {
  for (double k : {1000.0, 300.0}) {
    Config c = sim_config();
    c.sim.true_geometry.cable_stiffness_N_per_mm = k;
    const InLoopResult r = calibrate_in_loop(c, 7);
    std::printf("[ measured ] plant stiffness %.0f N/mm, fit assumes %.0f\n", k, c.calibration.cable_stiffness_N_per_mm);
    EXPECT_LE(r.calibrated.max_mm, 0.3) << k;
  }
}

// The problem the hanging states solve: one sample per pose at the model's lengths, the rigid
// cable model and the old sigmas (what `calibrate` did before) on the same plant.
TEST(ControllerSimPlant, WithoutHangingStatesTheRigidFitFails) {
  Config c = sim_config();
  c.calibration.cable_model = "rigid";
  c.calibration.cable_sigma_mm = 0.05;
  c.servo.calibration_slack_mm = 0;
  c.servo.calibration_pull_mm = 0;
  const InLoopResult r = calibrate_in_loop(c, 11, false);
  EXPECT_GT(r.fitted.max_mm, 1.0);  // whatever the gates say, the fit is millimetres off
}

// Distance of a point from the square's outline (centre c, side a).
double square_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& c, double a) {
  const Eigen::Vector2d d = (p - c).cwiseAbs() - Eigen::Vector2d::Constant(a / 2);
  if (d.x() > 0 || d.y() > 0) return d.cwiseMax(0.0).norm();
  return -std::max(d.x(), d.y());
}

struct PathErrors {
  Landing camera, truth;
};

// Runs a circle (470 450 50) or square (470 450 100) with the visual correction and measures the
// path error of every camera frame (and of the true pose) while the shape itself is traced.
PathErrors run_shape(SimRig& rig, bool circle, std::int64_t id) {
  const Eigen::Vector2d c(470, 450);
  const Eigen::Vector2d start = circle ? Eigen::Vector2d(520, 450) : Eigen::Vector2d(420, 400);
  EXPECT_TRUE(rig.send(id, "goto", {start.x(), start.y()}).accepted);
  EXPECT_TRUE(rig.run_until_finished(id));
  const CommandAck ack = circle ? rig.send(id + 1, "circle", {470, 450, 50}) : rig.send(id + 1, "square", {470, 450, 100});
  EXPECT_TRUE(ack.accepted) << ack.reason;
  auto err = [&](const Eigen::Vector2d& p) { return circle ? std::abs((p - c).norm() - 50.0) : square_distance(p, c, 100); };
  PathErrors out;
  double sq_cam = 0, sq_true = 0;
  int n = 0;
  std::uint64_t seen = rig.cam.latest().generation;
  while (rig.ctl->status().finished_id != id + 1 && rig.now < 1e5) {
    rig.step();
    if (rig.ctl->status().mode != Mode::moving || rig.cam.latest().generation == seen) continue;
    seen = rig.cam.latest().generation;
    const double e_cam = err(rig.cam.latest().pose_mm);
    const double e_true = err(rig.last_pose_mm);
    sq_cam += e_cam * e_cam;
    sq_true += e_true * e_true;
    out.camera.max_mm = std::max(out.camera.max_mm, e_cam);
    out.truth.max_mm = std::max(out.truth.max_mm, e_true);
    ++n;
  }
  EXPECT_TRUE(rig.ctl->status().finished_ok) << rig.ctl->status().finished_reason;
  out.camera.rms_mm = std::sqrt(sq_cam / std::max(n, 1));
  out.truth.rms_mm = std::sqrt(sq_true / std::max(n, 1));
  return out;
}

TEST(ControllerSimPlant, CircleAndSquareWithTheVisualCorrectionAfterCalibration) {
  SimRig before(sim_config(), 3);
  for (int i = 0; i < 50; ++i) before.step();
  const PathErrors circle_before = run_shape(before, true, 10);
  const PathErrors square_before = run_shape(before, false, 20);

  SimRig rig(sim_config(), 3);
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "calibrate").accepted);
  ASSERT_TRUE(rig.run_until_finished(1, 1200));
  ASSERT_TRUE(rig.ctl->status().finished_ok) << rig.ctl->status().finished_reason;
  ASSERT_TRUE(rig.send(2, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(2));
  const PathErrors circle_after = run_shape(rig, true, 10);
  const PathErrors square_after = run_shape(rig, false, 20);
  std::printf("[ measured ] path error with the visual correction, camera-measured RMS/max (true pose RMS/max), mm:\n"
              "[ measured ]   circle 470 450 50: before %.3f/%.3f (%.3f/%.3f), after %.3f/%.3f (%.3f/%.3f)\n"
              "[ measured ]   square 470 450 100: before %.3f/%.3f (%.3f/%.3f), after %.3f/%.3f (%.3f/%.3f)\n",
              circle_before.camera.rms_mm, circle_before.camera.max_mm, circle_before.truth.rms_mm,
              circle_before.truth.max_mm, circle_after.camera.rms_mm, circle_after.camera.max_mm,
              circle_after.truth.rms_mm, circle_after.truth.max_mm, square_before.camera.rms_mm,
              square_before.camera.max_mm, square_before.truth.rms_mm, square_before.truth.max_mm,
              square_after.camera.rms_mm, square_after.camera.max_mm, square_after.truth.rms_mm,
              square_after.truth.max_mm);
  for (const PathErrors* e : {&circle_after, &square_after}) {
    EXPECT_LE(e->camera.rms_mm, 0.3);
    EXPECT_LE(e->camera.max_mm, 0.6);
  }
  EXPECT_GT(circle_before.camera.max_mm, 2 * circle_after.camera.max_mm);
  EXPECT_GT(square_before.camera.max_mm, 2 * square_after.camera.max_mm);
}

// verify measures the model's own landing error: each pose commanded through the model alone,
// measured at rest by the camera; against the simulator's true landing of the same steps.
TEST(ControllerSimPlant, VerifyMeasuresTheModelsLandingErrorAtUnvisitedPoses) {
  SimRig rig(sim_config(), 5);
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "goto", {430, 420}).accepted);  // a correction in effect before
  ASSERT_TRUE(rig.run_until_finished(1));
  const Eigen::Vector2d from = rig.ctl->status().commanded_mm;
  const auto poses = *calib::plan_verification_poses(rig.ctl->model(), rig.cfg.calibration, 12, 9, from);
  const CommandAck ack = rig.send(2, "verify", {12, 9});
  ASSERT_TRUE(ack.accepted) << ack.reason;
  EXPECT_EQ(rig.ctl->status().mode, Mode::verifying);
  ASSERT_TRUE(rig.run_until_finished(2));
  const ControllerStatus& s = rig.ctl->status();
  ASSERT_TRUE(s.finished_ok) << s.finished_reason;
  EXPECT_NE(s.finished_reason.find("RMS"), std::string::npos) << s.finished_reason;
  ASSERT_EQ(s.homing.iterations, 12);
  EXPECT_EQ(s.correction_mm, Eigen::Vector2d::Zero());
  double worst_diff_mm = 0, mean_true_mm = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector2d& p = poses[k];
    const double truth = (rig.sim.pose_for_steps(rig.ctl->model().steps_for_pose(p), p).pose_mm - p).norm();
    worst_diff_mm = std::max(worst_diff_mm, std::abs(s.homing.error_mm[k] - truth));
    mean_true_mm += truth / static_cast<double>(poses.size());
  }
  std::printf("[ measured ] verify, nominal model: true landing error mean %.3f mm; camera-measured within %.3f mm of it\n",
              mean_true_mm, worst_diff_mm);
  EXPECT_GT(mean_true_mm, 1.0);  // the nominal model is millimetres off: the check has something to see
  EXPECT_LT(worst_diff_mm, 0.08);  // the camera noise (0.03 mm a frame), averaged at rest
  EXPECT_EQ(rig.ctl->status().commanded_steps, rig.ctl->model().steps_for_pose(poses.back()));
}

}  // namespace
}  // namespace cdpr::control
