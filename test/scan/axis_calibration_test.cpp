// The calibration cylinder (r 21.5 mm) through the whole chain, against the truth: a rendered
// board calibrates the plane, 8 views at 45 deg give one circle each; radius without any scale
// factor, its spread over the views, f_cyl, and each view's centre (the axis) in the board frame.
#include "cdpr/scan/axis_calibration.hpp"

#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "cdpr/scan/plan.hpp"
#include "cdpr/sim/scan_render.hpp"
#include "scan_support.hpp"

namespace cdpr::scan {
namespace {

TEST(ScanAxis, CylinderRadiusWithoutScaleFactor) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  sim::ScanScene scene;
  scene.axis_mm = {1.0 * u(rng), 1.0 * u(rng)};
  scene.effects.read_noise_dn = 1.5;
  scene.effects.blur_px = 0.5;
  scene.effects.speckle = 0.15;
  sim::PlaneBoard board;
  board.origin_mm += Eigen::Vector2d(0.5 * u(rng), 0.5 * u(rng));
  board.angle_deg = 1.5 * u(rng);
  auto bf = sim::render_plane_board(scene.camera, board, scene.effects, rng());
  ASSERT_TRUE(bf);
  auto plane = calibrate_plane(test::view_of(*bf), {board.cols, board.rows, board.square_mm}, std::nullopt);
  ASSERT_TRUE(plane) << plane.error().message;
  // The truth in the board's frame.
  const Eigen::Rotation2Dd to_board(-board.angle_deg * std::numbers::pi / 180);
  const Eigen::Vector2d axis_board = to_board * (scene.axis_mm - board.origin_mm);
  std::vector<AxisView> views;
  for (const auto& e : regular_plan(1, 8, 10.0 + 4.0 * u(rng), 1.0)) {
    auto f = sim::render_scan(scene, {e.offset_mm, e.angle_deg}, rng());
    ASSERT_TRUE(f) << f.error().message;
    auto seg = plane_segment(test::view_of(*f), *plane);
    ASSERT_TRUE(seg) << seg.error().message;
    auto fit = fit_circle(seg->points_mm, seg->confidence);
    ASSERT_TRUE(fit) << fit.error().message;
    // One arc's centre is correlated with its radius: within the fit's own uncertainty.
    EXPECT_LE((fit->centre - axis_board).norm(), 4.0 * std::hypot(fit->sigma_cx, fit->sigma_cy) + 0.005) << e.image;
    EXPECT_LE(std::abs(fit->radius - 21.5), 4.0 * fit->sigma_r + 0.005) << e.image;
    views.push_back({e.image, e.angle_deg, e.offset_mm, *fit});
  }
  auto a = combine_axis_views(views, 21.5);
  ASSERT_TRUE(a) << a.error().message;
  std::printf("cylinder: radius %.5f mm (error %+.5f), std over 8 views %.5f, se %.5f, f_cyl %.6f +- %.6f, "
              "centre error %.5f mm, plane rms %.5f mm\n",
              a->radius_mm, a->radius_mm - 21.5, a->radius_std_mm, a->radius_se_mm, a->f_cyl, a->f_cyl_sigma,
              (a->centre_mm - axis_board).norm(), plane->rms_mm);
  EXPECT_LE(std::abs(a->radius_mm - 21.5), 0.01);
  EXPECT_LE(a->radius_std_mm, 0.01);
  EXPECT_LE(std::abs(a->f_cyl - 1.0), 0.0005);
  EXPECT_LE((a->centre_mm - axis_board).norm(), 0.01);
  auto back = parse_axis_yaml(format_axis_yaml(*a));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_NEAR(back->radius_mm, a->radius_mm, 1e-9);
  EXPECT_LE((back->centre_for(90.0) - views[2].fit.centre).norm(), 1e-9);
}

TEST(ScanAxis, CircleFitUncertaintyMatchesScatter) {
  // Points on a 60 deg arc with 0.01 mm noise: the fit's sigma_r must predict the radius scatter.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<double> r;
  double sigma = 0;
  for (int k = 0; k < 200; ++k) {
    std::vector<Eigen::Vector2d> p;
    for (int i = 0; i < 300; ++i) {
      const double t = -2.6 + 1.05 * i / 299.0;
      p.push_back(Eigen::Vector2d(1.0, -2.0) + (21.5 + g(rng)) * Eigen::Vector2d(std::cos(t), std::sin(t)));
    }
    auto f = fit_circle(p);
    ASSERT_TRUE(f);
    r.push_back(f->radius - 21.5);
    sigma += f->sigma_r / 200;
  }
  const auto s = test::stats(r);
  EXPECT_NEAR(s.rms, sigma, 0.25 * sigma);
  EXPECT_FALSE(fit_circle({{0, 0}, {1, 1}}));
}

}  // namespace
}  // namespace cdpr::scan
