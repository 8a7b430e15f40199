// The reconstruction's parts on exact shapes: elliptic Fourier descriptors reproduce a polygon,
// the harmonic count follows the data (few for a noisy circle, many for a square's corners),
// the merge of overlapping views, and the stacked mesh (ear-clipped caps of a notched section,
// watertight, the exact volume of a prism).
#include "cdpr/scan/profile.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "cdpr/scan/mesh.hpp"

namespace cdpr::scan {
namespace {

using V2 = Eigen::Vector2d;

// A closed polygon sampled every `step` mm along its edges.
std::vector<V2> densify(const std::vector<V2>& corners, double step) {
  std::vector<V2> out;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const V2 a = corners[i], b = corners[(i + 1) % corners.size()];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    for (int k = 0; k < n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
  return out;
}

// The view's points of an outline: those whose outward normal faces `dir`, with noise.
ViewPoints view_of(const std::vector<V2>& outline, double dir_deg, double noise, std::mt19937_64& rng, int id) {
  std::normal_distribution<double> g(0.0, noise);
  const V2 d(std::cos(dir_deg * std::numbers::pi / 180), std::sin(dir_deg * std::numbers::pi / 180));
  ViewPoints v;
  v.view = id;
  for (std::size_t i = 0; i < outline.size(); ++i) {
    const V2 e = outline[(i + 1) % outline.size()] - outline[(i + outline.size() - 1) % outline.size()];
    const V2 nrm = V2(e.y(), -e.x()).normalized();
    if (nrm.dot(d) < 0.2) continue;
    v.points_mm.push_back(outline[i] + g(rng) * nrm);
    v.confidence.push_back(nrm.dot(d));
  }
  return v;
}

const std::vector<V2> kNotched = {{-15, -9}, {15, -9}, {15, 9}, {7, 9}, {7, 7}, {2, 7}, {2, 9}, {-15, 9}};

TEST(ScanProfile, EllipticFourierReproducesAPolygon) {
  const auto p = densify(kNotched, 0.1);
  const auto f = fit_elliptic_fourier(p, 400);
  double mx = 0;
  for (const V2& q : f.sample(2000)) mx = std::max(mx, distance_to_polygon(q, kNotched));
  EXPECT_LT(mx, 0.05);
  EXPECT_NEAR(polygon_area(f.sample(4000)), polygon_area(kNotched), 0.5);
}

TEST(ScanProfile, HarmonicsFollowTheData) {
  std::mt19937_64 rng(5);
  std::vector<V2> circle;
  for (int i = 0; i < 2000; ++i) circle.push_back(10.0 * V2(std::cos(i * 2 * std::numbers::pi / 2000), std::sin(i * 2 * std::numbers::pi / 2000)));
  std::vector<ViewPoints> cv, sv;
  const auto square = densify(kNotched, 0.02);
  for (int k = 0; k < 8; ++k) {
    cv.push_back(view_of(circle, 45.0 * k, 0.01, rng, k));
    sv.push_back(view_of(square, 45.0 * k, 0.01, rng, k));
  }
  auto c = build_profile(cv);
  auto s = build_profile(sv);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(s) << s.error().message;
  // The noise is read from the data; a circle needs a handful of harmonics, corners many.
  EXPECT_NEAR(c->noise_mm, 0.01 / std::sqrt(4.0), 0.004);  // ~4 points per merged bin
  EXPECT_LT(c->efd.harmonics(), 20);
  EXPECT_GT(s->efd.harmonics(), 100);
  double cmax = 0, smax = 0;
  for (const V2& q : c->profile) cmax = std::max(cmax, std::abs(q.norm() - 10.0));
  for (const V2& q : s->profile) smax = std::max(smax, distance_to_polygon(q, kNotched));
  std::printf("circle: noise %.4f mm, %d harmonics, max error %.4f mm; notched: noise %.4f mm, %d harmonics, max %.4f mm\n",
              c->noise_mm, c->efd.harmonics(), cmax, s->noise_mm, s->efd.harmonics(), smax);
  EXPECT_LT(cmax, 0.01);
  EXPECT_LT(smax, 0.05);
  for (const V2& k : kNotched) EXPECT_LT(distance_to_polygon(k, s->profile), 0.1);
  EXPECT_FALSE(build_profile({}));
}

TEST(ScanMesh, NotchedPrismIsClosedWithItsVolume) {
  const auto p = densify(kNotched, 0.5);
  const auto tris = triangulate_polygon(p);
  EXPECT_EQ(tris.size(), p.size() - 2);
  double area = 0;
  for (const auto& t : tris) area += 0.5 * ((p[t[1]] - p[t[0]]).x() * (p[t[2]] - p[t[0]]).y() - (p[t[1]] - p[t[0]]).y() * (p[t[2]] - p[t[0]]).x());
  EXPECT_NEAR(area, polygon_area(kNotched), 1e-9);
  auto m = stack_mesh({{2.0, p}, {3.0, p}, {4.0, p}}, 400);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_TRUE(check_mesh(*m).watertight());
  // 400 points evenly along the outline cut the notch's corners a little; the prism spans 1.5..4.5.
  EXPECT_NEAR(mesh_volume(*m), 3.0 * polygon_area(kNotched), 0.002 * 3.0 * polygon_area(kNotched));
  auto ply = format_ply_binary(*m);
  EXPECT_NE(ply.find("element face " + std::to_string(m->triangles.size())), std::string::npos);
  // A mesh with a face missing is not watertight.
  m->triangles.pop_back();
  EXPECT_FALSE(check_mesh(*m).watertight());
  EXPECT_FALSE(stack_mesh({{2.0, p}, {2.0, p}}));
}

}  // namespace
}  // namespace cdpr::scan
