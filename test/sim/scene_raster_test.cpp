// Exactness of the coverage rasteriser against an independent computation: each pixel square
// clipped against the polygon (Sutherland-Hodgman), and the analytic area and centroid.
#include "cdpr/sim/scene_raster.hpp"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace cdpr::sim {
namespace {

using Poly = std::vector<Eigen::Vector2d>;

// Clips `subject` by the convex polygon `clip` (both counter-clockwise in their own sense:
// we clip against each edge's left side after orienting `clip` positively).
Poly clip_convex(Poly subject, Poly clip) {
  if (polygon_area(clip) < 0) std::reverse(clip.begin(), clip.end());
  for (std::size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const Eigen::Vector2d a = clip[i], b = clip[(i + 1) % clip.size()];
    auto side = [&](const Eigen::Vector2d& p) { return (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()); };
    Poly out;
    for (std::size_t j = 0; j < subject.size(); ++j) {
      const Eigen::Vector2d p = subject[j], q = subject[(j + 1) % subject.size()];
      const double sp = side(p), sq = side(q);
      if (sp >= 0) out.push_back(p);
      if ((sp >= 0) != (sq >= 0)) out.push_back(p + (q - p) * (sp / (sp - sq)));
    }
    subject = std::move(out);
  }
  return subject;
}

double pixel_coverage(const Poly& convex_polygon, int x, int y) {
  const Poly pixel{{x - 0.5, y - 0.5}, {x + 0.5, y - 0.5}, {x + 0.5, y + 0.5}, {x - 0.5, y + 0.5}};
  const Poly part = clip_convex(pixel, convex_polygon);
  return part.size() < 3 ? 0.0 : std::abs(polygon_area(part));
}

Poly rotated_square(Eigen::Vector2d c, double side, double angle) {
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle)), v(-u.y(), u.x());
  return {c - 0.5 * side * (u + v), c + 0.5 * side * (u - v), c + 0.5 * side * (u + v), c - 0.5 * side * (u - v)};
}

TEST(SceneRaster, CoverageEqualsExactPixelClipping) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(20.0, 60.0), ang(0.0, 3.2), side(3.0, 30.0);
  CoverageRaster raster;
  std::vector<Poly> polys;
  for (int i = 0; i < 12; ++i) polys.push_back(rotated_square({pos(rng), pos(rng)}, side(rng), ang(rng)));
  polys.push_back({{10.2, 10.7}, {60.9, 14.1}, {33.3, 70.05}});                     // triangle
  polys.push_back({{5.5, 5.5}, {25.5, 5.5}, {25.5, 15.5}, {5.5, 15.5}});           // on pixel edges
  polys.push_back({{30.25, 30.25}, {30.75, 30.25}, {30.75, 30.75}, {30.25, 30.75}});  // inside one pixel
  polys.push_back({{-7.3, 20.1}, {15.2, -4.4}, {30.0, 12.0}});                     // off the image
  for (const Poly& p : polys) {
    Poly ccw = p;
    raster.rasterize(ccw, 80, 80);
    double worst = 0, total = 0;
    for (int y = 0; y < 80; ++y) {
      for (int x = 0; x < 80; ++x) {
        const bool in = x >= raster.x0() && x < raster.x0() + raster.cols() && y >= raster.y0() &&
                        y < raster.y0() + raster.rows();
        const double c = in ? raster.at(x - raster.x0(), y - raster.y0()) : 0.0;
        worst = std::max(worst, std::abs(c - pixel_coverage(p, x, y)));
        total += c;
      }
    }
    EXPECT_LT(worst, 1e-10);
    // Inside the image, the total is the area of the polygon clipped to the image.
    const Poly image{{-0.5, -0.5}, {79.5, -0.5}, {79.5, 79.5}, {-0.5, 79.5}};
    EXPECT_NEAR(total, std::abs(polygon_area(clip_convex(p, image))), 1e-9);
  }
}

TEST(SceneRaster, SquareAreaAndCentroidMatchAnalyticValues) {
  // An 80 px landmark-sized square at a sub-pixel position, turned by 17 degrees, rasterised on
  // a 1080p-sized grid: coverage-weighted area and centroid against the polygon's own.
  const Poly sq = rotated_square({913.3721, 487.0917}, 80.0, 0.2967);
  CoverageRaster raster;
  raster.rasterize(sq, 1920, 1080);
  double area = 0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  for (int r = 0; r < raster.rows(); ++r) {
    for (int c = 0; c < raster.cols(); ++c) {
      const double a = raster.at(c, r);
      area += a;
      moment += a * Eigen::Vector2d(raster.x0() + c, raster.y0() + r);
    }
  }
  EXPECT_NEAR(area, 6400.0, 1e-8);
  const Eigen::Vector2d centroid = moment / area;
  // A pixel's coverage stands at its centre: the box filter biases a centroid by at most
  // 1/(8 * side) px for an axis-aligned square, and far less turned; far below 0.01 px.
  EXPECT_LT((centroid - polygon_centroid(sq)).norm(), 1e-3);
  EXPECT_LT((centroid - Eigen::Vector2d(913.3721, 487.0917)).norm(), 1e-3);
}

TEST(SceneRaster, EdgePositionIsExactAlongAnAxisAlignedEdge) {
  // Column sums of an axis-aligned rectangle give its left and right edges to rounding.
  const Poly rect{{10.3125, 4.0}, {50.8, 4.0}, {50.8, 30.0}, {10.3125, 30.0}};
  CoverageRaster raster;
  raster.rasterize(rect, 64, 40);
  const double row_sum = [&] {
    double s = 0;
    for (int c = 0; c < raster.cols(); ++c) s += raster.at(c, 10 - raster.y0());
    return s;
  }();
  EXPECT_NEAR(row_sum, 50.8 - 10.3125, 1e-12);
  EXPECT_NEAR(raster.at(10 - raster.x0(), 10 - raster.y0()), 10.5 - 10.3125, 1e-12);
  EXPECT_NEAR(raster.at(51 - raster.x0(), 10 - raster.y0()), 50.8 - 50.5, 1e-12);
}

TEST(SceneRaster, DegenerateInputGivesEmptyWindow) {
  CoverageRaster raster;
  const Poly two{{1, 1}, {5, 5}};
  raster.rasterize(two, 10, 10);
  EXPECT_EQ(raster.cols() * raster.rows(), 0);
  const Poly outside{{100, 100}, {110, 100}, {110, 110}};
  raster.rasterize(outside, 10, 10);
  EXPECT_EQ(raster.cols() * raster.rows(), 0);
  const Poly nan{{1, 1}, {std::nan(""), 5}, {3, 8}};
  raster.rasterize(nan, 10, 10);
  EXPECT_EQ(raster.cols() * raster.rows(), 0);
}

}  // namespace
}  // namespace cdpr::sim
