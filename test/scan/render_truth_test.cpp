// The renderer's truth checked independently: trace points on the analytic outline, projected
// where the camera puts them, the exact homography equal to the ray-plane intersection, and the
// connector's volume against its dimensions.
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "cdpr/sim/scan_render.hpp"

namespace cdpr::sim {
namespace {

TEST(ScanRenderTruth, CylinderTraceLiesOnTheCircleAndProjects) {
  ScanScene s;
  s.axis_mm = {0.7, -0.4};
  auto f = render_scan(s, {9.0, 30.0}, 1);
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_GT(f->trace.size(), 1000u);
  for (const auto& p : f->trace) {
    EXPECT_NEAR((p.plane_mm - s.axis_mm).norm(), 21.5, 1e-4);
    Eigen::Vector2d px;
    ASSERT_TRUE(s.camera.project({p.plane_mm.x(), p.plane_mm.y(), 0.0}, px));
    EXPECT_LE((px - p.px).norm(), 1e-9);
    // Seen from the camera's side (the -y half): the visible arc faces the head.
    EXPECT_LT(p.plane_mm.y() - s.axis_mm.y(), 0.0);
  }
}

TEST(ScanRenderTruth, HomographyIsTheRayPlaneIntersection) {
  const ScanCamera c;
  const Eigen::Matrix3d h = c.plane_homography();
  for (double x : {0.0, 200.0, 751.0}) {
    for (double y : {0.0, 300.0, 581.0}) {
      const Eigen::Vector3d q = h * Eigen::Vector3d(x, y, 1.0);
      EXPECT_LE((q.head<2>() / q.z() - c.pixel_to_plane({x, y})).norm(), 1e-9);
    }
  }
}

TEST(ScanRenderTruth, ConnectorVolumeFromItsDimensions) {
  ScanSolid s;
  s.kind = ScanSolid::Kind::connector;
  auto area = [&](double w, double h) {
    const double r = s.corner_radius_mm, c = s.chamfer_mm;
    return w * h - 2.0 * (4.0 - std::numbers::pi) * r * r / 4.0 - 2.0 * 0.5 * c * c - s.notch_width_mm * s.notch_depth_mm;
  };
  const double i = s.step_inset_mm;
  const double v = area(s.width_mm, s.height_mm) * s.step_z_mm +
                   area(s.width_mm - 2 * i, s.height_mm - 2 * i) * (s.length_mm - s.step_z_mm);
  EXPECT_NEAR(s.volume_mm3(), v, 1e-5 * v);
  EXPECT_EQ(s.corners(1.0).size(), 8u);
  EXPECT_FALSE(render_scan(ScanScene{}, {30.0, 0.0}, 1));  // beyond the solid's length
}

}  // namespace
}  // namespace cdpr::sim
