// The connector through the whole chain against the renderer's exact truth: a rendered board
// calibrates the plane, a rendered cylinder the axis, and 7 sections x 8 views of the connector
// (both sides of its step, with sensor noise, blur and speckle) are reconstructed: each
// section's filtered profile against the true outline (RMS, max, corners), the sections'
// centroids against the truth's (no shear), the stacked mesh (watertight, its volume against
// the true solid's over the same span). The reconstruction is in the board's frame, which is
// the object's frame turned by the board's angle; the truth is turned the same way.
#include "cdpr/scan/reconstruct.hpp"

#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "cdpr/scan/mesh.hpp"
#include "cdpr/scan/segment.hpp"
#include "cdpr/sim/scan_render.hpp"
#include "scan_support.hpp"

namespace cdpr::scan {
namespace {

using V2 = Eigen::Vector2d;

struct Scan {
  sim::ScanScene scene;
  sim::PlaneBoard board;
  Reconstruction rec;
  std::string error;
};

// Board, cylinder and connector rendered once for all the tests below.
const Scan& scan() {
  static const Scan s = [] {
    Scan r;
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    r.scene.axis_mm = {1.0 * u(rng), 1.0 * u(rng)};
    r.scene.effects.read_noise_dn = 1.5;
    r.scene.effects.blur_px = 0.5;
    r.scene.effects.speckle = 0.15;
    r.board.origin_mm += V2(0.5 * u(rng), 0.5 * u(rng));
    r.board.angle_deg = 1.5 * u(rng);
    auto bf = sim::render_plane_board(r.scene.camera, r.board, r.scene.effects, rng());
    auto plane = calibrate_plane(test::view_of(*bf), {r.board.cols, r.board.rows, r.board.square_mm}, std::nullopt);
    if (!plane) return r.error = plane.error().message, r;
    std::vector<AxisView> views;
    for (const auto& e : regular_plan(1, 8, 12.0, 1.0)) {
      auto f = sim::render_scan(r.scene, {e.offset_mm, e.angle_deg}, rng());
      auto seg = plane_segment(test::view_of(*f), *plane);
      auto fit = fit_circle(seg->points_mm, seg->confidence);
      views.push_back({e.image, e.angle_deg, e.offset_mm, *fit});
    }
    auto axis = combine_axis_views(views, 21.5);
    // The connector: 7 sections 3 mm apart, the step (16.5 mm) halfway between two of them.
    r.scene.solid.kind = sim::ScanSolid::Kind::connector;
    std::vector<sim::ScanFrame> frames;
    std::vector<ScanImage> images;
    const auto plan = regular_plan(7, 8, 3.0, 3.0);
    for (const auto& e : plan) frames.push_back(*sim::render_scan(r.scene, {e.offset_mm, e.angle_deg}, rng()));
    for (std::size_t i = 0; i < plan.size(); ++i) images.push_back({test::view_of(frames[i]), plan[i]});
    auto rec = reconstruct_scan(images, *plane, *axis);
    if (!rec) return r.error = rec.error().message, r;
    r.rec = std::move(*rec);
    return r;
  }();
  return s;
}

std::vector<V2> turned(const std::vector<V2>& p, double deg) {
  const Eigen::Rotation2Dd rot(deg * std::numbers::pi / 180.0);
  std::vector<V2> out;
  for (const V2& q : p) out.push_back(rot * q);
  return out;
}

TEST(ScanReconstruct, ConnectorProfilesMatchTheTrueOutline) {
  const Scan& s = scan();
  ASSERT_EQ(s.error, "");
  ASSERT_EQ(s.rec.sections.size(), 7u);
  for (const auto& sec : s.rec.sections) {
    const auto truth = turned(s.scene.solid.section(sec.offset_mm), -s.board.angle_deg);
    std::vector<double> d;
    for (const V2& p : sec.profile.profile) d.push_back(distance_to_polygon(p, truth));
    // The other way too: every stretch of the true outline has the profile near it.
    double uncovered = 0;
    for (std::size_t i = 0; i < truth.size(); i += 10) uncovered = std::max(uncovered, distance_to_polygon(truth[i], sec.profile.profile));
    double corner = 0;
    for (const V2& c : turned(s.scene.solid.corners(sec.offset_mm), -s.board.angle_deg)) {
      corner = std::max(corner, distance_to_polygon(c, sec.profile.profile));
    }
    const auto st = test::stats(d);
    std::printf("section %5.2f mm: %zu raw, %zu merged, noise %.4f mm, %d harmonics; profile to truth rms %.4f max %.4f, "
                "truth to profile max %.4f, corners max %.4f mm\n",
                sec.offset_mm, sec.profile.raw_points, sec.profile.merged.size(), sec.profile.noise_mm,
                sec.profile.efd.harmonics(), st.rms, st.max_abs, uncovered, corner);
    EXPECT_LE(st.rms, 0.03) << sec.offset_mm;
    EXPECT_LE(st.max_abs, 0.1) << sec.offset_mm;
    EXPECT_LE(uncovered, 0.1) << sec.offset_mm;
    EXPECT_LE(corner, 0.1) << sec.offset_mm;
  }
}

TEST(ScanReconstruct, NoShearBetweenSections) {
  const Scan& s = scan();
  ASSERT_EQ(s.error, "");
  std::vector<double> z;
  std::vector<V2> err;
  for (const auto& sec : s.rec.sections) {
    z.push_back(sec.offset_mm);
    err.push_back(sec.profile.centroid_mm - polygon_centroid(turned(s.scene.solid.section(sec.offset_mm), -s.board.angle_deg)));
  }
  V2 at0, slope;
  fit_axis_line(z, err, at0, slope);
  const double e0 = (at0 + slope * z.front()).norm(), e1 = (at0 + slope * z.back()).norm();
  std::printf("axis: centroid error line %.4f mm at %.1f mm, %.4f mm at %.1f mm (slope %.5f mm/mm)\n", e0, z.front(), e1,
              z.back(), slope.norm());
  EXPECT_LE(e0, 0.01);
  EXPECT_LE(e1, 0.01);
}

TEST(ScanReconstruct, MeshIsWatertightWithTheTrueVolume) {
  const Scan& s = scan();
  ASSERT_EQ(s.error, "");
  std::vector<StackSection> st;
  for (const auto& sec : s.rec.sections) st.push_back({sec.offset_mm, sec.profile.profile});
  auto m = stack_mesh(st);
  ASSERT_TRUE(m) << m.error().message;
  const MeshCheck c = check_mesh(*m);
  EXPECT_TRUE(c.watertight()) << c.boundary_edges << " boundary, " << c.non_manifold_edges << " non-manifold, "
                              << c.degenerate_triangles << " degenerate";
  // The STL as written, its vertices welded back by their coordinates: closed as well.
  auto back = parse_stl_binary(format_stl_binary(*m));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(check_mesh(*back).watertight());
  EXPECT_EQ(back->vertices.size(), m->vertices.size());
  // The true solid over the span the stack covers.
  const auto span = stack_span(st);
  const auto& solid = s.scene.solid;
  const double lo = std::clamp(solid.step_z_mm, span[0], span[1]);
  const double truth = polygon_area(solid.section(0.0)) * (lo - span[0]) + polygon_area(solid.section(solid.length_mm)) * (span[1] - lo);
  const double v = mesh_volume(*m);
  std::printf("mesh: %zu vertices, %zu triangles, volume %.2f mm^3, truth %.2f mm^3 over %.1f..%.1f mm (%+.3f %%)\n",
              m->vertices.size(), m->triangles.size(), v, truth, span[0], span[1], 100.0 * (v / truth - 1.0));
  EXPECT_LE(std::abs(v / truth - 1.0), 0.005);
}

}  // namespace
}  // namespace cdpr::scan
