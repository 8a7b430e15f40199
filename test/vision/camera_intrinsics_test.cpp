// The distortion model against OpenCV's own projectPoints.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "cdpr/vision/camera_intrinsics.hpp"

namespace cdpr::vision {
namespace {

CameraIntrinsics webcam() {
  CameraIntrinsics c;
  c.fx = 1450;
  c.fy = 1452;
  c.cx = 961.2;
  c.cy = 538.4;
  c.dist = {-0.12, 0.05, 0.0004, -0.0003, -0.01, 0, 0, 0};
  c.width = 1920;
  c.height = 1080;
  return c;
}

TEST(CameraIntrinsics, DistortMatchesProjectPointsAndUndistortInverts) {
  const CameraIntrinsics c = webcam();
  const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const std::vector<double> d(c.dist.begin(), c.dist.begin() + 5);
  for (double x = -0.6; x <= 0.6; x += 0.3) {
    for (double y = -0.35; y <= 0.35; y += 0.35) {
      std::vector<cv::Point3d> obj{{x, y, 1}};
      std::vector<cv::Point2d> img;
      cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, d, img);
      const Point2 ideal{c.fx * x + c.cx, c.fy * y + c.cy};
      const Point2 p = c.distort(ideal);
      EXPECT_NEAR(p.x, img[0].x, 1e-9);
      EXPECT_NEAR(p.y, img[0].y, 1e-9);
      const Point2 back = c.undistort(p);
      EXPECT_NEAR(back.x, ideal.x, 1e-6);
      EXPECT_NEAR(back.y, ideal.y, 1e-6);
    }
  }
}

}  // namespace
}  // namespace cdpr::vision
