// Settle detection and averaging of a measurement at rest (control/rest_measurement.hpp), and
// the calibration poses' visiting order (calib/pose_planner.hpp).
#include <gtest/gtest.h>

#include <random>

#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/control/rest_measurement.hpp"

namespace cdpr::control {
namespace {

TEST(RestMeasurement, FramesAtRestEndOnceTheirMeanIsPreciseEnough) {
  // sigma 0.03 per frame, wanted 0.015: (0.03 / 0.015)^2 = 4 frames.
  RestMeasurement r(3.0, 0.015, 3, 10);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.03);
  int added = 0;
  bool done = false;
  while (!done && added < 10) {
    done = r.add(Eigen::Vector2d(100 + noise(rng), 200 + noise(rng)), 0.03);
    ++added;
  }
  EXPECT_TRUE(done);
  EXPECT_EQ(added, 4);
  EXPECT_NEAR(r.sigma(), 0.015, 1e-12);
  EXPECT_LT((r.mean() - Eigen::Vector2d(100, 200)).norm(), 0.1);
}

TEST(RestMeasurement, AMovingRobotIsNotMeasuredUntilItStops) {
  RestMeasurement r(3.0, 0.015, 3, 5);
  // Moving 1 mm per frame: never three frames within 3 sigma of their mean.
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(r.add(Eigen::Vector2d(10.0 + i, 0), 0.03)) << i;
  EXPECT_EQ(r.frames(), 1);
  // Stopped at 50: the frames taken while it moved are gone, the mean is the rest pose.
  EXPECT_FALSE(r.add(Eigen::Vector2d(50, 0), 0.03));
  EXPECT_FALSE(r.add(Eigen::Vector2d(50.01, 0), 0.03));
  EXPECT_FALSE(r.add(Eigen::Vector2d(49.99, 0), 0.03));
  EXPECT_TRUE(r.add(Eigen::Vector2d(50, 0.01), 0.03));
  EXPECT_EQ(r.frames(), 4);
  EXPECT_NEAR(r.mean().x(), 50.0, 1e-9);
}

TEST(RestMeasurement, NoisyFramesStopAtTheFrameLimit) {
  // Frames reporting 0.1 mm noise can never average to 0.015 within 5 frames: done at 5.
  RestMeasurement r(3.0, 0.015, 3, 5);
  int added = 0;
  while (!r.add(Eigen::Vector2d(0.05 * (added % 2), 0), 0.1)) ++added;
  EXPECT_EQ(added + 1, 5);
  EXPECT_NEAR(r.sigma(), 0.1 / std::sqrt(5.0), 1e-12);
}

TEST(PoseOrder, TwoOptShortensTheNearestNeighbourTourAndKeepsThePoses) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(100, 800);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Eigen::Vector2d> poses;
    for (int i = 0; i < 30; ++i) poses.emplace_back(u(rng), u(rng));
    const Eigen::Vector2d home(470, 450);
    const auto ordered = calib::order_for_travel(poses, home, home);
    ASSERT_EQ(ordered.size(), poses.size());
    auto key = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    };
    auto a = poses, b = ordered;
    std::sort(a.begin(), a.end(), key);
    std::sort(b.begin(), b.end(), key);
    EXPECT_EQ(a, b);
    EXPECT_LT(calib::travel_mm(home, ordered, home), calib::travel_mm(home, poses, home));
    // 2-opt's local optimum: no reversal shortens it further.
    auto again = calib::order_for_travel(ordered, home, home);
    EXPECT_NEAR(calib::travel_mm(home, again, home), calib::travel_mm(home, ordered, home), 1e-6);
  }
}

TEST(PoseOrder, ASquareIsVisitedAroundNotAcross) {
  // From (0, 0) through the other three corners and back: the perimeter, 40 mm (crossing the
  // diagonal would be 44.1 mm).
  const std::vector<Eigen::Vector2d> poses{{10, 10}, {0, 10}, {10, 0}};
  const auto ordered = calib::order_for_travel(poses, {0, 0}, {0, 0});
  EXPECT_NEAR(calib::travel_mm({0, 0}, ordered, {0, 0}), 40.0, 1e-9);
}

TEST(CommandSpeed, AnOptionalLastNumberIsThePathSpeed) {
  const double circle[] = {470, 450, 50, 200};
  auto c = parse_command(1, "circle", circle, "");
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(command_speed_mm_s(*c), std::optional<double>(200));
  const double plain[] = {470, 450, 50};
  EXPECT_EQ(command_speed_mm_s(*parse_command(1, "circle", plain, "")), std::nullopt);
  const double go[] = {500, 400, 80};
  EXPECT_EQ(command_speed_mm_s(*parse_command(1, "goto", go, "")), std::optional<double>(80));
  const double cal[] = {20};
  EXPECT_EQ(command_speed_mm_s(*parse_command(1, "calibrate", cal, "")), std::nullopt);
  const double zero[] = {470, 450, 50, 0};
  EXPECT_FALSE(parse_command(1, "circle", zero, "").has_value());
  const double too_many[] = {470, 450, 50, 100, 1};
  EXPECT_FALSE(parse_command(1, "circle", too_many, "").has_value());
}

}  // namespace
}  // namespace cdpr::control
