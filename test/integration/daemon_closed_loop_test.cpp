// Issue 6's acceptance run: cdpr-servod on config/sim.yaml (simulated grbl board behind a real
// pseudo-terminal, simulated camera through the real JPEG -> vision path, a true geometry that
// differs from the nominal one), driven over real LCM on the loopback with `cdpr ctl`.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <filesystem>

#include "support/closed_loop_turn.hpp"
#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"

namespace cdpr::test {
namespace {

const Eigen::Vector2d kCenter(470, 450);
constexpr double kRadius_mm = 50;   // a 100 mm circle
constexpr double kSide_mm = 100;    // a 100 mm square

struct Runs {
  PathErrors circle, square;            // camera-measured
  PathErrors true_circle, true_square;  // the simulator's truth at the same frames
};

Runs run_shapes(const std::string& url, const std::string& dir, const std::string& tag) {
  Runs r;
  // Each shape starts where the effector already is, so every recorded point belongs to it.
  EXPECT_EQ(ctl(url, "--wait goto 520 450").exit_code, 0);
  const std::string circle_csv = dir + "/" + tag + "_circle.csv";
  const CtlResult c = ctl(url, "--record " + circle_csv + " circle 470 450 50");
  EXPECT_EQ(c.exit_code, 0) << c.err;
  r.circle = circle_errors(recorded_points(circle_csv), kCenter, kRadius_mm);
  r.true_circle = circle_errors(recorded_true_points(circle_csv), kCenter, kRadius_mm);
  EXPECT_EQ(ctl(url, "--wait goto 420 400").exit_code, 0);
  const std::string square_csv = dir + "/" + tag + "_square.csv";
  const CtlResult s = ctl(url, "--record " + square_csv + " square 470 450 100");
  EXPECT_EQ(s.exit_code, 0) << s.err;
  r.square = square_errors(recorded_points(square_csv), kCenter, kSide_mm);
  r.true_square = square_errors(recorded_true_points(square_csv), kCenter, kSide_mm);
  std::printf("[ measured ] %s calibration, camera-measured: circle RMS %.3f max %.3f mm (%d frames), square RMS %.3f "
              "max %.3f mm (%d frames)\n",
              tag.c_str(), r.circle.rms_mm, r.circle.max_mm, r.circle.points, r.square.rms_mm, r.square.max_mm,
              r.square.points);
  std::printf("[ measured ] %s calibration, true (simulator): circle RMS %.3f max %.3f mm (%d frames), square RMS %.3f "
              "max %.3f mm (%d frames)\n",
              tag.c_str(), r.true_circle.rms_mm, r.true_circle.max_mm, r.true_circle.points, r.true_square.rms_mm,
              r.true_square.max_mm, r.true_square.points);
  return r;
}

TEST(DaemonClosedLoop, CalibrationMakesHomingAndPathsAccurate) {
  const ClosedLoopTurn turn;  // not alongside the other long closed-loop run
  const std::string dir = testing::TempDir() + "/closed_loop";
  std::filesystem::create_directories(dir);
  const std::string url = test_lcm_url();
  ChildProcess daemon({servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url,
                       "--state-dir", dir},
                      {}, dir + "/servod.log");
  ASSERT_TRUE(wait_for_daemon(url, 60)) << daemon.log();

  // Refused commands move nothing: out of the workspace (the daemon's check) and malformed (the
  // daemon's parser; `cdpr ctl` refuses it locally before sending, exit 2).
  const CtlResult outside = ctl(url, "goto 5000 5000");
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_FALSE(outside.ack.value("accepted", true));
  EXPECT_NE(outside.ack.value("reason", std::string()).find("workspace"), std::string::npos) << outside.ack.dump();
  EXPECT_EQ(ctl(url, "goto 1").exit_code, 2);

  // Before calibration: homing from the power-up pose and the shapes.
  const CtlResult home0 = ctl(url, "--wait home");
  ASSERT_EQ(home0.exit_code, 0) << home0.err << daemon.log();
  const auto home0_errors = home0.ack.value("error_mm", std::vector<double>{});
  ASSERT_FALSE(home0_errors.empty());
  std::printf("[ measured ] homing before calibration: %zu iterations, first error %.3f mm, last %.3f mm\n",
              home0_errors.size(), home0_errors.front(), home0_errors.back());
  const Runs before = run_shapes(url, dir, "before");

  const CtlResult cal = ctl(url, "--wait --wait-timeout-s 600 calibrate");
  ASSERT_EQ(cal.exit_code, 0) << cal.err << cal.ack.dump() << daemon.log();
  EXPECT_TRUE(std::filesystem::exists(dir + "/calibration.yaml"));

  // The calibration checked where it never measured: the model alone, the camera at rest.
  const CtlResult check = ctl(url, "--wait verify 6 3");
  ASSERT_EQ(check.exit_code, 0) << check.err << check.ack.dump();
  const auto check_errors = check.ack.value("error_mm", std::vector<double>{});
  ASSERT_EQ(check_errors.size(), 6u) << check.ack.dump();
  for (double e : check_errors) {
    EXPECT_GE(e, 0.0) << "a pose where the camera did not see the effector";
    EXPECT_LE(e, 0.5);
  }
  std::printf("[ measured ] verify 6 after calibration: %s\n", check.ack.value("reason", std::string()).c_str());

  // After calibration: homing from an offset pose, then the shapes.
  ASSERT_EQ(ctl(url, "--wait goto 495 430").exit_code, 0);
  const CtlResult home1 = ctl(url, "--wait home");
  ASSERT_EQ(home1.exit_code, 0) << home1.err;
  const auto home1_errors = home1.ack.value("error_mm", std::vector<double>{});
  ASSERT_FALSE(home1_errors.empty());
  std::printf("[ measured ] homing after calibration: %zu iterations, first error %.3f mm, last %.3f mm\n",
              home1_errors.size(), home1_errors.front(), home1_errors.back());
  EXPECT_LE(home1_errors.size(), 3u);
  EXPECT_LE(home1_errors.back(), 0.1);
  const Runs after = run_shapes(url, dir, "after");

  // Judged by the camera and by the truth: a camera bias the servo follows shows in the second.
  for (const PathErrors* e : {&after.circle, &after.square, &after.true_circle, &after.true_square}) {
    EXPECT_GT(e->points, 30);
    EXPECT_LE(e->rms_mm, 0.3);
    EXPECT_LE(e->max_mm, 0.6);
  }
  // "Clearly worse before": at least twice the RMS error.
  EXPECT_GT(before.circle.rms_mm, 2 * after.circle.rms_mm);
  EXPECT_GT(before.square.rms_mm, 2 * after.square.rms_mm);

  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(20), std::optional<int>(0)) << daemon.log();
}

}  // namespace
}  // namespace cdpr::test
