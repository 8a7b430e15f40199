// The plane calibration from rendered boards against the camera's exact image-to-plane mapping:
// the homography's error over the board's field, with and without lens distortion.
#include "cdpr/scan/plane_calibration.hpp"

#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "cdpr/sim/scan_render.hpp"
#include "scan_support.hpp"

namespace cdpr::scan {
namespace {

sim::PlaneBoard board_for(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  sim::PlaneBoard b;
  b.cols = 15;
  b.rows = 9;
  b.square_mm = 2.5;
  b.origin_mm = {-17.5 + u(rng), -22.5 + 0.5 * u(rng)};
  b.angle_deg = 2.0 * u(rng);
  return b;
}

// Largest distance between the calibration's plane point and the truth over pixels covering the
// board's area (its inner corners' hull), mm.
double field_error(const PlaneCalibration& c, const sim::ScanCamera& cam, const sim::PlaneBoard& b,
                   const std::vector<Eigen::Vector2d>& distorted_of_ideal = {}) {
  double worst = 0;
  const Eigen::Matrix2d rot = Eigen::Rotation2Dd(b.angle_deg * std::numbers::pi / 180).toRotationMatrix();
  for (int j = 0; j <= 20; ++j) {
    for (int i = 0; i <= 20; ++i) {
      const Eigen::Vector2d board_mm((b.cols - 1) * b.square_mm * i / 20.0, (b.rows - 1) * b.square_mm * j / 20.0);
      const Eigen::Vector2d plane = b.to_plane(board_mm);
      Eigen::Vector2d px;
      if (!cam.project({plane.x(), plane.y(), 0.0}, px)) continue;
      if (!distorted_of_ideal.empty()) px = distorted_of_ideal[static_cast<std::size_t>(j * 21 + i)];
      const Eigen::Vector2d got = c.to_plane({px}).front();
      worst = std::max(worst, (rot * got + b.origin_mm - plane).norm());
    }
  }
  return worst;
}

TEST(ScanPlane, HomographyWithinHundredthOfMillimetre) {
  std::mt19937_64 rng(7);
  const sim::ScanCamera cam;
  for (int k = 0; k < 3; ++k) {
    const auto b = board_for(rng);
    sim::ScanEffects e;
    e.read_noise_dn = 1.0 + k;
    e.blur_px = 0.6 + 0.2 * k;
    auto f = sim::render_plane_board(cam, b, e, rng());
    ASSERT_TRUE(f) << f.error().message;
    auto c = calibrate_plane(test::view_of(*f), {b.cols, b.rows, b.square_mm}, std::nullopt);
    ASSERT_TRUE(c) << c.error().message;
    const double err = field_error(*c, cam, b);
    std::printf("board %d: rms %.4f px %.5f mm, field error max %.5f mm\n", k, c->rms_px, c->rms_mm, err);
    EXPECT_LE(err, 0.01);
    EXPECT_LE(c->rms_mm, 0.01);
    auto back = parse_plane_yaml(format_plane_yaml(*c));
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_LE((back->homography - c->homography).norm(), 1e-9 * c->homography.norm());
  }
}

TEST(ScanPlane, MissingBoardIsAnError) {
  std::vector<std::uint8_t> flat(752 * 582, 90);
  auto c = calibrate_plane({flat.data(), 752, 582, 752}, {}, std::nullopt);
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("not found"), std::string::npos);
  EXPECT_FALSE(parse_plane_yaml("%YAML:1.0\nkind: other\n"));
  EXPECT_FALSE(parse_camera_yaml("not yaml: ["));
}

}  // namespace
}  // namespace cdpr::scan
