// The controller's modes against a simulated plant: a board double that executes moves, a robot
// whose true geometry differs from the model, and a camera with noise and latency.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <sstream>
#include <random>
#include <thread>

#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/runtime/controller_worker.hpp"
#include "board_double.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::control {
namespace {

using test::BoardDouble;
using test::CameraDouble;

struct Rig {
  Config cfg;
  RobotModel nominal;
  RobotModel truth;
  double now = 0;
  BoardDouble board{&now};
  std::unique_ptr<Controller> ctl;
  // The daemon's worker, inline: a solve is done within the tick that asks for it, so the
  // simulated time does not depend on how long it takes.
  runtime::ControllerWorker worker{false};
  ControllerInput input;
  CameraDouble cam{11};
  bool camera = true;

  static Config make_config() {
    Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
    c.servo.settle_s = 0.1;
    c.servo.frames_per_measurement = 3;
    c.calibration.min_samples = 10;
    // A short look-ahead keeps the visual correction's delay small (a correction applies to the
    // lines not yet queued).
    c.control.max_queued_lines = 2;
    return c;
  }
  // geometry_error: anchors and drums off (calibration's job); otherwise only an offset in the
  // zero lengths (powered up 4 mm away from home) and 0.3 % drums, which the camera corrects.
  explicit Rig(bool geometry_error = true)
      : cfg(make_config()), nominal(*RobotModel::create(cfg.robot, cfg.drives)),
        truth(geometry_error ? make_truth(cfg, nominal) : make_offset_truth(cfg, nominal)) {
    ctl = std::make_unique<Controller>(controller_options(cfg), nominal, board, testing::TempDir() + "/controller_cal.yaml",
                                       testing::TempDir() + "/controller_samples.csv");
  }
  static RobotModel make_offset_truth(const Config& c, const RobotModel& nominal) {
    Config t = c;
    for (auto& d : *t.drives.effective_diameter_mm) d *= 1.003;
    const CableLengths l0 = nominal.lengths_mm(nominal.home_mm() + Eigen::Vector2d(3, -2.5));
    t.drives.length_at_zero_steps_mm = std::array<double, 4>{l0[0], l0[1], l0[2], l0[3]};
    return *RobotModel::create(t.robot, t.drives);
  }
  // Anchors off by a common shift and a few tenths of a millimetre each, drums by a few tenths
  // of a percent: the nominal model's commands stay nearly consistent for the true robot (large
  // per-cable errors make cables slack, which no geometry explains; see the README).
  static RobotModel make_truth(const Config& c, const RobotModel& nominal) {
    Config t = c;
    const double scale[4] = {1.0005, 0.9997, 1.0003, 0.9996};
    for (auto& a : t.robot.anchors_mm) a += Eigen::Vector2d(3, -2);
    for (int i = 0; i < 4; ++i) (*t.drives.effective_diameter_mm)[static_cast<std::size_t>(i)] *= scale[i];
    t.robot.anchors_mm[1] += Eigen::Vector2d(0.2, -0.1);
    t.robot.anchors_mm[2] += Eigen::Vector2d(-0.15, 0.25);
    t.robot.anchors_mm[3] += Eigen::Vector2d(0.1, 0.15);
    t.drives.length_at_zero_steps_mm = std::array<double, 4>{};
    for (int i = 0; i < 4; ++i) {
      (*t.drives.length_at_zero_steps_mm)[static_cast<std::size_t>(i)] = nominal.length_at_zero_steps_mm()[i];
    }
    return *RobotModel::create(t.robot, t.drives);
  }
  Eigen::Vector2d true_pose() const {
    MotorSteps s{};
    for (int k = 0; k < 4; ++k) {
      s[static_cast<std::size_t>(k)] = std::llround(board.snap_.reported_axis_mm[static_cast<std::size_t>(k)] * nominal.steps_per_mm(k));
    }
    return truth.forward(truth.lengths_for_steps(s), Eigen::Vector2d(470, 450)).pose_mm;
  }
  void step() {
    now += 0.002;
    const EffectorMeasurement& m = cam.step(now, [this] { return true_pose(); }, camera);
    input.now_s = now;
    input.latest = m;
    (void)runtime::tick_controller(*ctl, worker, input);
  }
  bool run_until_finished(std::int64_t id, double max_sim_s = 120) {
    const auto wall0 = std::chrono::steady_clock::now();
    const double end = now + max_sim_s;
    while (now < end && ctl->status().finished_id != id) {
      step();
      if (ctl->status().mode == Mode::calibrating && std::chrono::steady_clock::now() - wall0 > std::chrono::seconds(60)) break;
    }
    return ctl->status().finished_id == id;
  }
  CommandAck send(std::int64_t id, std::string_view name, std::vector<double> args = {}, std::string text = "") {
    auto c = parse_command(id, name, args, text);
    EXPECT_TRUE(c.has_value()) << (c ? "" : c.error().message);
    load_path_points(*c);  // as the daemon's telemetry thread does
    return ctl->submit(*c, now);
  }
};

TEST(Controller, HomingReachesHomeAndReportsIterations) {
  Rig rig;
  for (int i = 0; i < 50; ++i) rig.step();  // camera warms up
  ASSERT_TRUE(rig.send(1, "home").accepted);
  EXPECT_EQ(rig.ctl->status().mode, Mode::homing);
  ASSERT_TRUE(rig.run_until_finished(1)) << to_string(rig.ctl->status().mode) << " " << rig.ctl->status().fault_reason
                                          << " " << rig.ctl->status().finished_reason;
  const ControllerStatus& s = rig.ctl->status();
  EXPECT_TRUE(s.finished_ok) << s.finished_reason;
  EXPECT_TRUE(s.homed);
  EXPECT_EQ(s.mode, Mode::holding);
  EXPECT_GE(s.homing.iterations, 2);  // the first measurement sees the model error
  EXPECT_LE(s.homing.iterations, 5);
  EXPECT_GT(s.homing.error_mm[0], 1.0);
  EXPECT_LE(s.homing.error_mm[static_cast<std::size_t>(s.homing.iterations - 1)], rig.cfg.servo.homing_tolerance_mm);
  EXPECT_LT((rig.true_pose() - rig.nominal.home_mm()).norm(), 0.15);
  std::printf("[ measured ] homing: %d iterations, errors", s.homing.iterations);
  for (int i = 0; i < s.homing.iterations; ++i) std::printf(" %.3f", s.homing.error_mm[static_cast<std::size_t>(i)]);
  std::printf(" mm; final true error %.3f mm\n", (rig.true_pose() - rig.nominal.home_mm()).norm());
}

// A calibration made elsewhere (the drift monitor's self-calibration) replaces the model only at
// rest with no command running, and is written like an applied calibration.
TEST(Controller, AdoptsACalibrationOnlyAtRest) {
  Rig rig(false);
  test::TempDir dir("cdpr_adopt_");
  ASSERT_FALSE(dir.path().empty());
  const std::string cal_path = (dir / "calibration.yaml").string();
  rig.ctl = std::make_unique<Controller>(controller_options(rig.cfg), rig.nominal, rig.board, cal_path);
  for (int i = 0; i < 50; ++i) rig.step();
  calib::GeometryCalibration g;
  g.usable = true;
  g.mode = "self-calibration";
  g.robot = rig.nominal.robot();
  g.drives = rig.nominal.drives();
  std::array<double, 4> l0{};
  for (int i = 0; i < 4; ++i) l0[static_cast<std::size_t>(i)] = rig.nominal.length_at_zero_steps_mm()[i];
  l0[2] += 0.5;
  g.drives.length_at_zero_steps_mm = l0;
  g.sigma = calib::GeometrySigma{};
  ASSERT_TRUE(rig.send(1, "goto", {500, 420}).accepted);
  for (int i = 0; i < 20; ++i) rig.step();
  ASSERT_NE(rig.ctl->status().finished_id, 1) << "still moving";
  EXPECT_FALSE(rig.ctl->adopt_calibration(g)) << "never while a command runs";
  EXPECT_EQ(rig.ctl->status().calibration_generation, 0u);
  ASSERT_TRUE(rig.run_until_finished(1));
  calib::GeometryCalibration unusable = g;
  unusable.usable = false;
  EXPECT_FALSE(rig.ctl->adopt_calibration(unusable));
  const MotorSteps held = rig.ctl->status().commanded_steps;
  ASSERT_TRUE(rig.ctl->adopt_calibration(g));
  EXPECT_EQ(rig.ctl->status().calibration_generation, 1u);
  EXPECT_NEAR(rig.ctl->model().length_at_zero_steps_mm()[2], l0[2], 1e-12);
  for (int i = 0; i < 20; ++i) rig.step();
  EXPECT_EQ(rig.ctl->status().commanded_steps, held) << "the motors stay where they are";
  std::ifstream f(cal_path);
  std::stringstream text;
  text << f.rdbuf();
  EXPECT_NE(text.str().find("mode: self-calibration"), std::string::npos) << text.str();
}

// While moving the servo learns only the error across the path; along a long goto the model's
// error changes, so the goto ends with its end point measured at rest and corrected.
TEST(Controller, GotoEndsOnItsTargetAsTheCameraSeesIt) {
  Rig rig(false);  // drums 0.3 % off: an error that grows with the distance from home
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(1));
  const Eigen::Vector2d targets[] = {{700, 600}, {300, 330}, {680, 300}};
  std::int64_t id = 2;
  for (const Eigen::Vector2d& target : targets) {
    ASSERT_TRUE(rig.send(id, "goto", {target.x(), target.y()}).accepted);
    ASSERT_TRUE(rig.run_until_finished(id)) << rig.ctl->status().finished_reason;
    const ControllerStatus& s = rig.ctl->status();
    EXPECT_TRUE(s.finished_ok) << s.finished_reason;
    ASSERT_GE(s.homing.iterations, 1) << "the end point was measured";
    const double last = s.homing.error_mm[static_cast<std::size_t>(s.homing.iterations - 1)];
    EXPECT_LE(last, rig.cfg.servo.homing_tolerance_mm);
    const double true_error = (rig.true_pose() - target).norm();
    std::printf("[ measured ] goto (%.0f, %.0f): %d measurement(s) at rest, first %.3f mm, true end error %.3f mm\n",
                target.x(), target.y(), s.homing.iterations, s.homing.error_mm[0], true_error);
    EXPECT_LT(true_error, 0.15);
    ++id;
  }
}

// A goto whose end-point check cannot get within tolerance (here: a tolerance below the camera's
// noise) still arrived: it ends successfully, where it is, and says how far off; homing, whose
// whole job is the tolerance, fails instead.
TEST(Controller, GotoThatUsesUpItsEndPointChecksEndsWithItsResidual) {
  Rig rig(false);
  rig.cfg.servo.homing_tolerance_mm = 1e-6;
  rig.cfg.servo.homing_max_iterations = 2;
  rig.ctl = std::make_unique<Controller>(controller_options(rig.cfg), rig.nominal, rig.board);
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(1));
  EXPECT_FALSE(rig.ctl->status().finished_ok);
  EXPECT_NE(rig.ctl->status().finished_reason.find("homing failed"), std::string::npos) << rig.ctl->status().finished_reason;

  ASSERT_TRUE(rig.send(2, "goto", {650, 560}).accepted);
  ASSERT_TRUE(rig.run_until_finished(2)) << rig.ctl->status().finished_reason;
  const ControllerStatus& s = rig.ctl->status();
  EXPECT_TRUE(s.finished_ok) << s.finished_reason;
  EXPECT_EQ(s.mode, Mode::holding);
  EXPECT_EQ(s.homing.iterations, 2);
  EXPECT_NE(s.finished_reason.find("after 2 measurements at rest"), std::string::npos) << s.finished_reason;
  EXPECT_LT((rig.true_pose() - Eigen::Vector2d(650, 560)).norm(), 0.3) << "it still ends near its target";
  std::printf("[ measured ] %s\n", s.finished_reason.c_str());
}

TEST(Controller, VisualCorrectionShrinksPathError) {
  auto path_error = [](bool camera) {
    Rig rig(false);
    rig.camera = camera;
    for (int i = 0; i < 50; ++i) rig.step();
    EXPECT_TRUE(rig.send(10, "goto", {520, 450}).accepted);  // the circle's start
    EXPECT_TRUE(rig.run_until_finished(10));
    EXPECT_TRUE(rig.send(1, "circle", {470, 450, 50}).accepted);
    double sq = 0;
    int n = 0;
    while (rig.ctl->status().finished_id != 1 && rig.now < 60) {
      rig.step();
      if (rig.ctl->status().mode == Mode::moving) {
        const Eigen::Vector2d p = rig.true_pose();
        sq += std::pow(std::abs((p - Eigen::Vector2d(470, 450)).norm() - 50.0), 2);
        ++n;
      }
    }
    EXPECT_TRUE(rig.ctl->status().finished_ok) << rig.ctl->status().finished_reason;
    return std::sqrt(sq / std::max(n, 1));
  };
  const double open_loop = path_error(false);
  const double closed = path_error(true);
  std::printf("[ measured ] 100 mm circle, radius error RMS: open loop %.3f mm, visual correction %.3f mm\n",
              open_loop, closed);
  EXPECT_GT(open_loop, 2.0);
  EXPECT_LT(closed, open_loop / 2) << "open " << open_loop << " closed " << closed;
}

TEST(Controller, RefusesBadCommandsAndNothingMoves) {
  Rig rig;
  const CommandAck out = rig.send(1, "goto", {2000, 450});
  EXPECT_FALSE(out.accepted);
  EXPECT_FALSE(out.reason.empty());
  EXPECT_FALSE(rig.send(2, "circle", {470, 450, 600}).accepted);
  EXPECT_FALSE(rig.send(3, "path", {}, "/nonexistent/path.csv").accepted);
  for (int i = 0; i < 100; ++i) rig.step();
  EXPECT_EQ(rig.board.moves, 0);
  EXPECT_EQ(rig.ctl->status().mode, Mode::idle);

  EXPECT_FALSE(parse_command(4, "goto", std::vector<double>{1}, "").has_value());
  EXPECT_FALSE(parse_command(5, "dance", {}, "").has_value());
  EXPECT_FALSE(parse_command(6, "goto", std::vector<double>{std::nan(""), 1}, "").has_value());
  EXPECT_FALSE(parse_command(7, "calibrate", std::vector<double>{2.5}, "").has_value());
  EXPECT_FALSE(parse_command(7, "verify", std::vector<double>{0}, "").has_value());
  EXPECT_FALSE(parse_command(7, "verify", std::vector<double>{kMaxVerifyPoses + 1.0}, "").has_value());
  EXPECT_FALSE(parse_command(7, "verify", std::vector<double>{10, -1}, "").has_value());
  EXPECT_FALSE(parse_command(7, "verify", std::vector<double>{10, 1.5}, "").has_value());
  EXPECT_FALSE(parse_command(7, "verify", std::vector<double>{10, 1, 100}, "").has_value());
  ASSERT_TRUE(parse_command(7, "verify", std::vector<double>{10, 4}, "").has_value());
  EXPECT_FALSE(command_speed_mm_s(*parse_command(7, "verify", std::vector<double>{10, 4}, "")).has_value());

  ASSERT_TRUE(rig.send(8, "goto", {500, 500}).accepted);
  const CommandAck busy = rig.send(9, "goto", {400, 400});
  EXPECT_FALSE(busy.accepted);
  EXPECT_NE(busy.reason.find("busy"), std::string::npos);
}

TEST(Controller, EmergencyStopLatchesUntilCleared) {
  Rig rig;
  ASSERT_TRUE(rig.send(1, "goto", {600, 500}).accepted);
  rig.step();
  ASSERT_TRUE(rig.send(2, "estop").accepted);
  rig.step();
  EXPECT_EQ(rig.ctl->status().mode, Mode::fault);
  EXPECT_EQ(rig.ctl->status().finished_id, 1);
  EXPECT_FALSE(rig.ctl->status().finished_ok);
  EXPECT_FALSE(rig.send(3, "goto", {500, 500}).accepted);
  ASSERT_TRUE(rig.send(4, "clear").accepted);
  EXPECT_EQ(rig.ctl->status().mode, Mode::idle);
  EXPECT_FALSE(rig.ctl->status().homed);
  EXPECT_FALSE(rig.send(5, "clear").accepted);
  EXPECT_TRUE(rig.send(6, "goto", {500, 500}).accepted);
}

// A clear the board takes a while over is answered on a later tick: submit() returns at once
// (deferred, the control loop keeps ticking), the mode stays fault until the clear has ended,
// a second clear meanwhile is refused, and the answer is handed over once.
TEST(Controller, ASlowClearIsAnsweredOnALaterTickWithoutWaiting) {
  Rig rig;
  rig.board.clear_polls = 5;
  rig.step();
  ASSERT_TRUE(rig.send(1, "estop").accepted);
  rig.step();
  ASSERT_EQ(rig.ctl->status().mode, Mode::fault);
  const CommandAck first = rig.send(2, "clear");
  EXPECT_TRUE(first.deferred);
  EXPECT_FALSE(rig.ctl->take_deferred_ack().has_value());
  const CommandAck second = rig.send(3, "clear");
  EXPECT_FALSE(second.accepted);
  EXPECT_FALSE(second.deferred);
  EXPECT_NE(second.reason.find("already running"), std::string::npos) << second.reason;
  std::optional<CommandAck> answer;
  int ticks = 0;
  while (!answer && ticks < 100) {
    rig.step();
    ++ticks;
    answer = rig.ctl->take_deferred_ack();
    if (!answer) {
      EXPECT_EQ(rig.ctl->status().mode, Mode::fault) << "tick " << ticks;
    }
  }
  ASSERT_TRUE(answer.has_value());
  EXPECT_EQ(answer->id, 2);
  EXPECT_TRUE(answer->accepted) << answer->reason;
  EXPECT_EQ(ticks, 5);  // one link poll per control tick
  EXPECT_EQ(rig.ctl->status().mode, Mode::idle);
  EXPECT_FALSE(rig.ctl->take_deferred_ack().has_value());
  EXPECT_TRUE(rig.send(4, "goto", {500, 500}).accepted);
}

TEST(Controller, LinkFaultAndLostCameraEndInFault) {
  Rig rig;
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "goto", {700, 700}).accepted);
  rig.step();
  rig.board.raise(LinkFault::alarm, "ALARM:1 hard limit");
  rig.step();
  EXPECT_EQ(rig.ctl->status().mode, Mode::fault);
  EXPECT_NE(rig.ctl->status().fault_reason.find("ALARM:1"), std::string::npos);

  Rig lost;
  for (int i = 0; i < 50; ++i) lost.step();
  ASSERT_TRUE(lost.send(1, "circle", {470, 450, 50}).accepted);
  lost.camera = false;
  while (lost.ctl->status().mode == Mode::moving && lost.now < 30) lost.step();
  EXPECT_EQ(lost.ctl->status().mode, Mode::fault);
  EXPECT_NE(lost.ctl->status().fault_reason.find("landmarks lost"), std::string::npos);
}

// The board's port vanished mid-path and came back: the command ends failed with the reason,
// nothing moves by itself, and `clear` keeps `homed` only if the board kept its position (the
// position is adopted either way).
void lose_board_mid_path(bool board_reset) {
  Rig rig(false);
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(1));
  ASSERT_TRUE(rig.ctl->status().homed);
  ASSERT_TRUE(rig.send(2, "goto", {600, 520}).accepted);
  for (int i = 0; i < 100; ++i) rig.step();
  rig.board.raise(LinkFault::disconnected, "/dev/ttyACM0: read failed: Input/output error");
  rig.board.snap_.port_open = false;
  rig.step();
  const ControllerStatus& st = rig.ctl->status();
  EXPECT_EQ(st.mode, Mode::fault);
  EXPECT_EQ(st.finished_id, 2);
  EXPECT_FALSE(st.finished_ok);
  EXPECT_NE(st.finished_reason.find("Input/output error"), std::string::npos) << st.finished_reason;
  // Back (the double's clear_fault() then succeeds), at a position of its own.
  rig.board.snap_.port_open = true;
  rig.board.snap_.reopens = 1;
  rig.board.snap_.board_was_reset = board_reset;
  rig.board.snap_.reported_axis_mm = board_reset ? std::array<double, 4>{} : std::array<double, 4>{3, -2, 1, 4};
  const int moves = rig.board.moves;
  for (int i = 0; i < 200; ++i) rig.step();
  EXPECT_EQ(rig.ctl->status().mode, Mode::fault);  // latched until clear
  ASSERT_TRUE(rig.send(3, "clear").accepted);
  for (int i = 0; i < 200; ++i) rig.step();
  EXPECT_EQ(rig.board.moves, moves);  // motion never resumes by itself
  EXPECT_EQ(rig.ctl->status().mode, Mode::idle);
  EXPECT_EQ(rig.ctl->status().homed, !board_reset);
  const MotorSteps adopted = rig.ctl->status().commanded_steps;
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(adopted[static_cast<std::size_t>(k)],
              std::llround(rig.board.snap_.reported_axis_mm[static_cast<std::size_t>(k)] * rig.nominal.steps_per_mm(k)));
  }
}

TEST(Controller, BoardBackWithItsPositionStaysHomedAndIsAdopted) { lose_board_mid_path(false); }
TEST(Controller, BoardBackAfterAResetIsNotHomed) { lose_board_mid_path(true); }

TEST(Controller, CalibrationInTheLoopAppliesAModelThatHomesFaster) {
  Rig rig;
  for (int i = 0; i < 50; ++i) rig.step();
  ASSERT_TRUE(rig.send(1, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(1));
  const int before = rig.ctl->status().homing.iterations;
  ASSERT_TRUE(rig.send(2, "calibrate", {20}).accepted);
  ASSERT_TRUE(rig.run_until_finished(2, 600));
  ASSERT_TRUE(rig.ctl->status().finished_ok) << rig.ctl->status().finished_reason;
  EXPECT_EQ(rig.ctl->status().calibration_generation, 1u);
  ASSERT_TRUE(rig.ctl->last_calibration().has_value());
  // What calibration is for: commanding a pose through the applied model puts the real robot
  // there, far better than the nominal model does.
  const RobotModel& m = rig.ctl->model();
  double nominal_max = 0, calibrated_max = 0;
  for (double x = 150; x <= 800; x += 130) {
    for (double y = 150; y <= 760; y += 122) {
      const Eigen::Vector2d p(x, y);
      auto land = [&](const RobotModel& model) {
        return (rig.truth.forward(rig.truth.lengths_for_steps(model.steps_for_pose(p)), p).pose_mm - p).norm();
      };
      nominal_max = std::max(nominal_max, land(rig.nominal));
      calibrated_max = std::max(calibrated_max, land(m));
    }
  }
  std::printf("[ measured ] landing error over a 6x6 grid: nominal model %.3f mm, calibrated %.3f mm (max)\n",
              nominal_max, calibrated_max);
  EXPECT_GT(nominal_max, 3.0);
  EXPECT_LT(calibrated_max, 0.3);
  ASSERT_TRUE(rig.send(3, "home").accepted);
  ASSERT_TRUE(rig.run_until_finished(3));
  EXPECT_TRUE(rig.ctl->status().finished_ok);
  EXPECT_LE(rig.ctl->status().homing.iterations, 2);
  EXPECT_LE(rig.ctl->status().homing.iterations, before);
  EXPECT_LT((rig.true_pose() - rig.nominal.home_mm()).norm(), 0.15);
  std::printf("[ measured ] homing iterations before calibration %d, after %d\n", before,
              rig.ctl->status().homing.iterations);
}

}  // namespace
}  // namespace cdpr::control
