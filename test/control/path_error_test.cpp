// Path error (cross-track distance to the whole path): zero on the path, known distances off it,
// and the same distance PathPiece::distance_mm computes.
#include "cdpr/control/path_error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace cdpr::control {
namespace {

constexpr double kPi = std::numbers::pi;

Path circle(double cx, double cy, double r) {
  auto p = make_circle({cx, cy}, r);
  EXPECT_TRUE(p);
  return *p;
}

Path square(double cx, double cy, double side) {
  auto p = make_square({cx, cy}, side);
  EXPECT_TRUE(p);
  return *p;
}

TEST(PathError, PointsOnTheCircleAndSquareAreZero) {
  const Path c = circle(470, 450, 50);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 37; ++i) pts.push_back(c.point(c.length_mm() * i / 36.0));
  const PathErrorStats e = path_error(c, pts);
  EXPECT_EQ(e.count, pts.size());
  EXPECT_LT(e.max_mm, 1e-9);
  EXPECT_LT(e.rms_mm, 1e-9);

  const Path s = square(470, 450, 100);
  pts.clear();
  for (int i = 0; i <= 40; ++i) pts.push_back(s.point(s.length_mm() * i / 40.0));
  const PathErrorStats es = path_error(s, pts);
  EXPECT_EQ(es.count, 41u);
  EXPECT_LT(es.max_mm, 1e-9);
}

TEST(PathError, OffsetPointsHaveKnownDistances) {
  // Circle r = 50 around (470, 450): radial offsets are the distances, inside or outside.
  const Path c = circle(470, 450, 50);
  const std::vector<Eigen::Vector2d> cp = {{520.3, 450}, {470, 399.5}, {470 - 49.0, 450}, {470, 450 + 52.0}};
  const PathErrorStats e = path_error(c, cp);
  ASSERT_EQ(e.distance_mm.size(), 4u);
  EXPECT_NEAR(e.distance_mm[0], 0.3, 1e-9);
  EXPECT_NEAR(e.distance_mm[1], 0.5, 1e-9);
  EXPECT_NEAR(e.distance_mm[2], 1.0, 1e-9);
  EXPECT_NEAR(e.distance_mm[3], 2.0, 1e-9);
  EXPECT_NEAR(e.max_mm, 2.0, 1e-9);
  EXPECT_NEAR(e.mean_mm, (0.3 + 0.5 + 1.0 + 2.0) / 4, 1e-9);
  EXPECT_NEAR(e.rms_mm, std::sqrt((0.09 + 0.25 + 1.0 + 4.0) / 4), 1e-9);

  // Square side 100 around (470, 450): edges at x 420/520, y 400/500.
  const Path s = square(470, 450, 100);
  const std::vector<Eigen::Vector2d> sp = {
      {470, 399.2},   // 0.8 outside the top edge
      {519.0, 460},   // 1.0 inside the right edge
      {470, 450},     // centre: 50 from every edge
      {523, 504},     // beyond a corner: distance to the corner (3, 4) -> 5
      {421.5, 498.0}, // inside near a corner: nearest edge 1.5 (left), 2.0 (bottom)
  };
  const PathErrorStats es = path_error(s, sp);
  EXPECT_NEAR(es.distance_mm[0], 0.8, 1e-9);
  EXPECT_NEAR(es.distance_mm[1], 1.0, 1e-9);
  EXPECT_NEAR(es.distance_mm[2], 50.0, 1e-9);
  EXPECT_NEAR(es.distance_mm[3], 5.0, 1e-9);
  EXPECT_NEAR(es.distance_mm[4], 1.5, 1e-9);
  const ClosestPoint corner = closest_point(s, {523, 504});
  EXPECT_NEAR((corner.point_mm - Eigen::Vector2d(520, 500)).norm(), 0, 1e-9);
}

TEST(PathError, ClosestPointOfAnArcIsItsNearestEndOutsideTheSweep) {
  // Quarter arc from angle 0 to pi/2 (from +x toward +y) of r = 10 around the origin.
  auto arc = make_circle({0, 0}, 10, 0.0, kPi / 2);
  ASSERT_TRUE(arc);
  const ClosestPoint in = closest_point(*arc, {7.0 * std::cos(0.3), 7.0 * std::sin(0.3)});
  EXPECT_NEAR(in.distance_mm, 3.0, 1e-9);
  EXPECT_NEAR(in.point_mm.x(), 10 * std::cos(0.3), 1e-9);
  // At angle -pi/2 (not swept): closest are the ends (10, 0) and (0, 10); (0, -10) is sqrt(200) from (10, 0).
  const ClosestPoint out = closest_point(*arc, {0, -10});
  EXPECT_NEAR(out.distance_mm, std::sqrt(200.0), 1e-9);
  EXPECT_NEAR((out.point_mm - Eigen::Vector2d(10, 0)).norm(), 0, 1e-9);
  // A clockwise (negative sweep) arc covers the other quarter.
  auto cw = make_circle({0, 0}, 10, 0.0, -kPi / 2);
  ASSERT_TRUE(cw);
  EXPECT_NEAR(closest_point(*cw, {0, -12}).distance_mm, 2.0, 1e-9);
}

TEST(PathError, AgreesWithThePieceDistanceHelper) {
  // Seeded random points against a polyline + circle: the closest point's distance must equal
  // the minimum of PathPiece::distance_mm over the pieces.
  auto poly = make_polyline({{400, 400}, {520, 410}, {500, 520}, {430, 480}});
  ASSERT_TRUE(poly);
  const Path c = circle(470, 450, 50);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(350, 600);
  const Path* paths[] = {&*poly, &c};
  for (const Path* path : paths) {
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector2d p(u(rng), u(rng));
      double want = 1e300;
      for (const auto& piece : path->pieces) want = std::min(want, piece.distance_mm(p, 0, piece.length_mm()));
      const ClosestPoint got = closest_point(*path, p);
      ASSERT_NEAR(got.distance_mm, want, 1e-9) << p.transpose();
      EXPECT_NEAR((got.point_mm - p).norm(), got.distance_mm, 1e-9);
    }
  }
}

TEST(PathError, NoPointsAndEmptyPath) {
  const Path c = circle(470, 450, 50);
  const PathErrorStats none = path_error(c, std::vector<Eigen::Vector2d>{});
  EXPECT_EQ(none.count, 0u);
  EXPECT_EQ(none.rms_mm, 0);
  EXPECT_EQ(none.max_mm, 0);
  const Path stay = make_line({100, 200}, {100, 200});  // empty: the point itself
  EXPECT_NEAR(closest_point(stay, {103, 204}).distance_mm, 5.0, 1e-12);
  const PathErrorStats pooled = summarize_distances({3, 4});
  EXPECT_NEAR(pooled.rms_mm, std::sqrt(12.5), 1e-12);
  EXPECT_EQ(pooled.max_mm, 4);
}

}  // namespace
}  // namespace cdpr::control
