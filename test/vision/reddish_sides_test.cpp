// Reddish material right beyond a landmark's side (src/vision/refine.cpp, relocate_reddish_sides):
// an orange band 2 px wide between the red paper and a light bar is a second excess-red step
// inside the side's levels. The excess-red line lands between the two steps; located again on
// the chroma signal normal to orange, the side is where the paper ends.
#include <gtest/gtest.h>

#include <cmath>

#include "../src/vision/refine.hpp"
#include "../src/vision/signal.hpp"
#include "synth.hpp"

namespace cdpr::vision::detail {
namespace {

using test::Quad;

// The right side's offset (px, + outward) of a fit from the truth square, at the side's middle.
double right_offset(const SquareFit& f, const Quad& truth) {
  const Point2 a = truth[1], b = truth[2];
  const double L = std::hypot(b.x - a.x, b.y - a.y);
  const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;
  const Point2 m{0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
  const Line& l = f.lines[1];
  const double s = l.nx * nx + l.ny * ny > 0 ? 1.0 : -1.0;
  return s * (l.c - (l.nx * m.x + l.ny * m.y));
}

// The square's right side moved outward by d0..d1 px (a band along it).
Quad band(const Quad& q, double d0, double d1) {
  const Point2 a = q[1], b = q[2];
  const double L = std::hypot(b.x - a.x, b.y - a.y);
  const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;
  auto at = [&](Point2 p, double d) { return Point2{p.x + nx * d, p.y + ny * d}; };
  return {at(a, d0), at(a, d1), at(b, d1), at(b, d0)};
}

// The blurred, noisy 8-bit render of img, refined from corners 0.7 / 0.5 px off the truth
// (plain) and then with its coloured sides relocated (fit).
bool fit_and_relocate(const cv::Mat& img, const Quad& truth, std::uint64_t seed, SquareFit& plain, SquareFit& fit) {
  const cv::Mat bgr8 = test::finish(img, 0.8, 1.0, seed);
  const BgrSignal sig{test::bgr_view(bgr8)};
  Quad coarse = truth;
  for (auto& p : coarse) p = {p.x + 0.7, p.y - 0.5};
  RefineScratch scratch;
  if (!refine_square(sig, coarse, 2.0, nullptr, scratch, plain)) return false;
  fit = plain;
  relocate_reddish_sides(sig, 2.0, nullptr, scratch, fit, 1.0);
  return true;
}

TEST(ReddishSides, AnOrangeBandBesideASideDoesNotMoveIt) {
  const Quad truth = test::square({200.3, 150.6}, 90.0, 0.02);
  cv::Mat img = test::background(400, 300, {128, 128, 128});
  test::paint_quad(img, band(truth, 0.0, 2.0), {40, 120, 215});     // orange card, BGR
  test::paint_quad(img, band(truth, 2.0, 14.0), {205, 205, 205});  // a light bar beyond it
  test::paint_quad(img, truth, {40, 30, 200});                     // the red paper
  SquareFit plain, fit;
  ASSERT_TRUE(fit_and_relocate(img, truth, 7, plain, fit));
  // The excess-red line alone is pushed out by the band (so this test can fail) ...
  EXPECT_GT(std::abs(right_offset(plain, truth)), 0.2);
  // ... the relocated one is not, and the other sides stay where they were.
  EXPECT_LT(std::abs(right_offset(fit, truth)), 0.05);
  for (const std::size_t k : {0u, 2u, 3u}) {
    EXPECT_NEAR(fit.lines[k].c, plain.lines[k].c, 1e-9) << k;
  }
}

TEST(ReddishSides, GreySurroundingsLeaveTheFitAlone) {
  const Quad truth = test::square({180.7, 140.2}, 80.0, -0.03);
  cv::Mat img = test::background(360, 280, {128, 128, 128});
  test::paint_quad(img, band(truth, 1.0, 12.0), {30, 30, 30});  // a dark bar 1 px beyond
  test::paint_quad(img, truth, {40, 30, 200});
  const cv::Mat bgr8 = test::finish(img, 0.8, 1.0, 11);
  const BgrSignal sig{test::bgr_view(bgr8)};
  RefineScratch scratch;
  SquareFit plain;
  ASSERT_TRUE(refine_square(sig, truth, 2.0, nullptr, scratch, plain));
  SquareFit fit = plain;
  relocate_reddish_sides(sig, 2.0, nullptr, scratch, fit, 1.0);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(fit.lines[k].c, plain.lines[k].c) << k;
}

// A grey band 1.5 px wide (a platform's rim) between the paper and a green board: excess red
// steps paper -> grey -> board inside the side's levels, so its line lies between the steps;
// on the chroma signal that nulls the board's colour the grey and the board are both zero.
TEST(ReddishSides, AGreyBandBeforeAGreenBoardDoesNotMoveTheSides) {
  const Quad truth = test::square({200.3, 150.6}, 90.0, 0.02);
  cv::Mat img = test::background(400, 300, {68, 132, 58});  // green board, BGR
  test::paint_quad(img, test::square({200.3, 150.6}, 93.0, 0.02), {200, 200, 200});  // the rim
  test::paint_quad(img, truth, {40, 30, 200});
  SquareFit plain, fit;
  ASSERT_TRUE(fit_and_relocate(img, truth, 13, plain, fit));
  const double half = 45.0;
  const Point2 c{200.3, 150.6};
  for (std::size_t k = 0; k < 4; ++k) {
    // Each side's distance from the centre against the truth's (the square is turned 0.02 rad).
    auto out_of = [&](const SquareFit& f) { return std::abs(f.lines[k].nx * c.x + f.lines[k].ny * c.y - f.lines[k].c) - half; };
    EXPECT_GT(out_of(plain), 0.2) << k;  // the excess-red line is pushed out (this test can fail)
    EXPECT_LT(std::abs(out_of(fit)), 0.05) << k;
  }
}

}  // namespace
}  // namespace cdpr::vision::detail
