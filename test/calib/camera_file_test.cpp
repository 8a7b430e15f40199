// The camera file loader on files OpenCV writes, and on files it must refuse.
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/core.hpp>

#include "cdpr/calib/camera_file.hpp"

namespace cdpr::calib {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(CameraFile, LoadsOpenCvYaml) {
  vision::CameraIntrinsics c;
  c.fx = 1450;
  c.fy = 1452;
  c.cx = 961.2;
  c.cy = 538.4;
  c.dist = {-0.12, 0.05, 0.0004, -0.0003, -0.01, 0, 0, 0};
  const std::string path = ::testing::TempDir() + "cam_ok.yml";
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat(std::vector<double>(c.dist.begin(), c.dist.begin() + 5)).reshape(1, 1);
    fs << "image_width" << 1920 << "image_height" << 1080;
  }
  auto r = load_camera_intrinsics(path);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r->fx, c.fx);
  EXPECT_DOUBLE_EQ(r->cy, c.cy);
  EXPECT_DOUBLE_EQ(r->dist[4], c.dist[4]);
  EXPECT_EQ(r->width, 1920);
  EXPECT_TRUE(r->has_distortion());
}

TEST(CameraFile, BadFilesAreErrors) {
  auto missing = load_camera_intrinsics("/nonexistent/cam.yml");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("not found"), std::string::npos);
  const std::string no_k = write_temp("cam_nok.yml", "%YAML:1.0\n---\nimage_width: 1920\n");
  auto a = load_camera_intrinsics(no_k);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("camera_matrix"), std::string::npos);
  const std::string garbage = write_temp("cam_garbage.yml", "this is: [not, {an opencv file\n");
  EXPECT_FALSE(load_camera_intrinsics(garbage));
  const std::string bad_d = write_temp(
      "cam_badd.yml",
      "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [1000, 0, 960, 0, 1000, 540, 0, 0, 1]\n"
      "distortion_coefficients: !!opencv-matrix\n  rows: 1\n  cols: 3\n  dt: d\n  data: [0.1, 0.2, 0.3]\n");
  auto b = load_camera_intrinsics(bad_d);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("distortion_coefficients"), std::string::npos);
  const std::string neg_f = write_temp(
      "cam_negf.yml",
      "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [-5, 0, 960, 0, 1000, 540, 0, 0, 1]\n");
  EXPECT_FALSE(load_camera_intrinsics(neg_f));
}

}  // namespace
}  // namespace cdpr::calib
