// The fronto-parallel square constraint (src/vision/square_constraint.cpp): exact squares stay
// put (also with non-square pixels), and noisy lines come out closer to the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../src/vision/refine.hpp"

namespace cdpr::vision::detail {
namespace {

// The four outward lines (top, right, bottom, left) of a square centred on c, half side h, rotated
// by a, in square-pixel space, then mapped to ideal pixels p = pp + (q - pp) / s.
std::array<Line, 4> square_lines(Point2 c, double h, double a, double sx = 1, double sy = 1, Point2 pp = {0, 0}) {
  std::array<Line, 4> l;
  for (std::size_t k = 0; k < 4; ++k) {
    const double ang = a - 1.5707963267948966 + static_cast<double>(k) * 1.5707963267948966;
    const double nx = std::cos(ang), ny = std::sin(ang);
    const double off = nx * c.x + ny * c.y + h;
    // n . q = off with q = pp + s (p - pp).
    const double mx = nx * sx, my = ny * sy;
    const double cc = off - nx * pp.x - ny * pp.y + mx * pp.x + my * pp.y;
    const double norm = std::hypot(mx, my);
    l[k] = {mx / norm, my / norm, cc / norm};
  }
  return l;
}

double corner_rms(const SquareFit& a, const SquareFit& b) {
  double s = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    s += std::pow(a.corners_ideal[k].x - b.corners_ideal[k].x, 2) + std::pow(a.corners_ideal[k].y - b.corners_ideal[k].y, 2);
  }
  return std::sqrt(s / 4);
}

TEST(SquareConstraint, ExactSquaresStayPut) {
  SquareFit truth;
  ASSERT_TRUE(finish_geometry(square_lines({500.3, 300.7}, 40.2, 0.2), nullptr, truth));
  SquareFit f = truth;
  constrain_to_square(f, 1, 1, {0, 0}, nullptr);
  EXPECT_LT(corner_rms(f, truth), 1e-9);
  // Non-square pixels: a square in square-pixel space is a rectangle in ideal pixels.
  const double sx = 1.0012, sy = 0.9988;
  const Point2 pp{960, 540};
  SquareFit rect;
  ASSERT_TRUE(finish_geometry(square_lines({1500.3, 800.7}, 55.5, -0.03, sx, sy, pp), nullptr, rect));
  SquareFit g = rect;
  constrain_to_square(g, sx, sy, pp, nullptr);
  EXPECT_LT(corner_rms(g, rect), 1e-9);
  // ... which the constraint in ideal pixels would wrongly squash (so the test can fail).
  SquareFit wrong = rect;
  constrain_to_square(wrong, 1, 1, pp, nullptr);
  EXPECT_GT(corner_rms(wrong, rect), 0.03);
}

TEST(SquareConstraint, AveragesNoiseOverTheFourSides) {
  SquareFit truth;
  ASSERT_TRUE(finish_geometry(square_lines({700.4, 450.9}, 50.1, 0.05), nullptr, truth));
  std::mt19937 rng(2026);
  std::normal_distribution<double> off(0.0, 0.1), ang(0.0, 0.002);
  double before = 0, after = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::array<Line, 4> l = truth.lines;
    for (std::size_t k = 0; k < 4; ++k) {
      // Turned about the side's midpoint and shifted: the typical error of one side's fit.
      const Point2 a = truth.corners_ideal[k], b = truth.corners_ideal[(k + 1) % 4];
      const Point2 m{0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
      const double da = ang(rng);
      const double nx = l[k].nx * std::cos(da) - l[k].ny * std::sin(da);
      const double ny = l[k].nx * std::sin(da) + l[k].ny * std::cos(da);
      l[k] = {nx, ny, nx * m.x + ny * m.y + off(rng)};
    }
    SquareFit f;
    ASSERT_TRUE(finish_geometry(l, nullptr, f));
    before += std::pow(corner_rms(f, truth), 2);
    constrain_to_square(f, 1, 1, {0, 0}, nullptr);
    EXPECT_NEAR(f.side_ratio, 1.0, 1e-9);
    after += std::pow(corner_rms(f, truth), 2);
  }
  EXPECT_LT(std::sqrt(after / 200), 0.8 * std::sqrt(before / 200));
}

// A side's line moved outward by `d` px (its normal kept).
Line pushed(const Line& l, double d) { return {l.nx, l.ny, l.c + d}; }

TEST(SquareSides, TheSignalThatKeepsTheSquareSquareIsChosen) {
  SquareFit truth;
  ASSERT_TRUE(finish_geometry(square_lines({640.2, 360.8}, 42.5, 0.04), nullptr, truth));
  // Right side: excess red right, luma 0.8 px out (a bar beside the edge); the merged line near
  // luma (8 : 1 on JPEG). Bottom side: luma right, excess red 0.6 px in (reddish material).
  SquareFit f;
  std::array<Line, 4> merged = truth.lines;
  merged[1] = pushed(truth.lines[1], 0.71);
  merged[2] = pushed(truth.lines[2], -0.07);
  ASSERT_TRUE(finish_geometry(merged, nullptr, f));
  f.chroma_lines = truth.lines;
  f.luma_lines = truth.lines;
  f.luma_lines[1] = pushed(truth.lines[1], 0.8);
  f.chroma_lines[2] = pushed(truth.lines[2], -0.6);
  f.disagree = {false, true, true, false};
  choose_square_sides(f, 1, 1, {0, 0}, nullptr);
  EXPECT_LT(corner_rms(f, truth), 1e-9);
  // Sides that agree are left as merged, even when the square is off.
  SquareFit g;
  ASSERT_TRUE(finish_geometry(merged, nullptr, g));
  const SquareFit before = g;
  g.chroma_lines = g.luma_lines = merged;
  choose_square_sides(g, 1, 1, {0, 0}, nullptr);
  EXPECT_LT(corner_rms(g, before), 1e-12);
  // A choice that makes the square hardly squarer (within the noise) is not taken.
  SquareFit h;
  std::array<Line, 4> near = truth.lines;
  near[1] = pushed(truth.lines[1], 0.1);
  ASSERT_TRUE(finish_geometry(near, nullptr, h));
  const SquareFit near_before = h;
  h.chroma_lines = h.luma_lines = near;
  h.chroma_lines[1] = truth.lines[1];  // 0.1 px squarer than merged
  h.luma_lines[1] = pushed(truth.lines[1], 0.45);
  h.disagree = {false, true, false, false};
  choose_square_sides(h, 1, 1, {0, 0}, nullptr);
  EXPECT_LT(corner_rms(h, near_before), 1e-12);
}

}  // namespace
}  // namespace cdpr::vision::detail
