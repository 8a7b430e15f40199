// The renderer's camera model must project exactly as cv::projectPoints (the detector and the
// camera calibration use OpenCV's model, so any difference would be a truth error).
#include "cdpr/sim/camera_model.hpp"

#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace cdpr::sim {
namespace {

struct Case {
  CameraIntrinsics k;
  CameraPlacement p;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  out.push_back({});  // fronto-parallel, no distortion
  Case distorted;
  distorted.k.fx_px = 1452.7;
  distorted.k.fy_px = 1449.3;
  distorted.k.cx_px = 963.8;
  distorted.k.cy_px = 544.2;
  distorted.k.distortion = {-0.115, 0.062, 0.0007, -0.0004, -0.011};
  out.push_back(distorted);
  Case tilted = distorted;
  tilted.p.tilt_x_deg = 7.5;
  tilted.p.tilt_y_deg = -6.5;
  tilted.p.roll_deg = 3.0;
  tilted.p.distance_mm = 1300;
  out.push_back(tilted);
  Case strong;
  strong.k.distortion = {0.21, -0.4, -0.002, 0.003, 0.15};
  strong.p.tilt_x_deg = -12;
  strong.p.tilt_y_deg = 9;
  out.push_back(strong);
  return out;
}

TEST(CameraModel, ProjectsExactlyAsOpenCvProjectPoints) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> ux(-150.0, 1100.0), uy(-150.0, 1050.0), uz(-60.0, 60.0);
  for (const Case& c : cases()) {
    auto cam = CameraModel::create(c.k, c.p);
    ASSERT_TRUE(cam) << cam.error().message;
    std::vector<cv::Point3d> world;
    for (int i = 0; i < 300; ++i) world.emplace_back(ux(rng), uy(rng), uz(rng));
    const Eigen::Vector3d r = cam->rvec(), t = cam->translation_mm();
    const cv::Matx33d k(c.k.fx_px, 0, c.k.cx_px, 0, c.k.fy_px, c.k.cy_px, 0, 0, 1);
    std::vector<double> dist(c.k.distortion.begin(), c.k.distortion.end());
    std::vector<cv::Point2d> ref;
    cv::projectPoints(world, cv::Vec3d(r.x(), r.y(), r.z()), cv::Vec3d(t.x(), t.y(), t.z()), k, dist, ref);
    double worst = 0;
    for (std::size_t i = 0; i < world.size(); ++i) {
      const Eigen::Vector2d p = cam->project({world[i].x, world[i].y, world[i].z});
      worst = std::max(worst, std::hypot(p.x() - ref[i].x, p.y() - ref[i].y));
    }
    EXPECT_LT(worst, 1e-9) << "largest difference to cv::projectPoints, px";
  }
}

TEST(CameraModel, PlacementLooksAtTargetFromDistance) {
  CameraPlacement p;
  p.tilt_x_deg = 8;
  p.tilt_y_deg = -5;
  auto cam = CameraModel::create(CameraIntrinsics{}, p);
  ASSERT_TRUE(cam);
  const Eigen::Vector2d c = cam->project(p.target_mm);
  EXPECT_NEAR(c.x(), 959.5, 1e-9);  // the target is on the optical axis
  EXPECT_NEAR(c.y(), 539.5, 1e-9);
  EXPECT_NEAR(cam->depth_mm(p.target_mm), 1450.0, 1e-9);
  const Eigen::Vector3d centre = -cam->rotation().transpose() * cam->translation_mm();
  EXPECT_NEAR((centre - p.target_mm).norm(), 1450.0, 1e-9);
}

TEST(CameraModel, DefaultScaleIsAboutOnePixelPerMillimetre) {
  auto cam = CameraModel::create(CameraIntrinsics{}, CameraPlacement{});
  ASSERT_TRUE(cam);
  EXPECT_NEAR(cam->scale_px_per_mm(0.0), 1.0, 1e-9);
  EXPECT_NEAR(cam->scale_px_per_mm(-25.0), 1450.0 / 1425.0, 1e-9);  // nearer plane looks larger
  // Fronto-parallel: world axes map to image axes, +y down in both.
  const Eigen::Vector2d o = cam->project({0, 0, 0});
  EXPECT_NEAR(o.x(), 959.5 - 470.0, 1e-9);
  EXPECT_NEAR(o.y(), 539.5 - 450.0, 1e-9);
}

TEST(CameraModel, RejectsBadNumbers) {
  CameraIntrinsics k;
  k.fx_px = 0;
  EXPECT_FALSE(CameraModel::create(k, {}));
  k = {};
  k.distortion[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(CameraModel::create(k, {}));
  k = {};
  k.width_px = 0;
  EXPECT_FALSE(CameraModel::create(k, {}));
  CameraPlacement p;
  p.distance_mm = -1;
  auto bad = CameraModel::create({}, p);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("distance"), std::string::npos);
  p = {};
  p.tilt_x_deg = 85;
  EXPECT_FALSE(CameraModel::create({}, p));
  EXPECT_FALSE(CameraModel::from_pose({}, Eigen::Vector3d(std::nan(""), 0, 0), Eigen::Vector3d::Zero()));
}

}  // namespace
}  // namespace cdpr::sim
