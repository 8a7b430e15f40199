// Camera calibration on real photographs: OpenCV's own 9x6 chessboard samples from Debian's
// opencv-doc (left01..left14.jpg; left10 does not exist upstream), gzip-compressed or not.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/calib/calibration_file.hpp"
#include "cdpr/calib/camera_calibration.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::calib {
namespace {

namespace fs = std::filesystem;

struct Photos {
  const cdpr::test::TempDir tmp{"cdpr_camera_"};
  const fs::path dir = tmp.path();
  std::vector<std::string> files;
  Photos() {
    const fs::path src = "/usr/share/doc/opencv-doc/examples/data";
    for (int i = 1; i <= 14; ++i) {
      const std::string name = (i < 10 ? "left0" : "left") + std::to_string(i) + ".jpg";
      const fs::path out = dir / name;
      if (fs::exists(src / name)) {
        fs::copy_file(src / name, out);
      } else if (fs::exists(src / (name + ".gz"))) {
        const std::string cmd = "gzip -dc '" + (src / (name + ".gz")).string() + "' > '" + out.string() + "'";
        if (std::system(cmd.c_str()) != 0) continue;
      } else {
        continue;
      }
      files.push_back(out.string());
    }
  }
};

TEST(CameraCalibration, OpenCvSampleChessboardBelowHalfAPixel) {
  Photos photos;
  ASSERT_GE(photos.files.size(), 13u) << "install opencv-doc (scripts/setup-deps)";
  CameraCalibrationOptions o;  // 9x6 inner corners
  o.square_mm = 30.0;
  auto r = calibrate_camera(photos.files, o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->image_width, 640);
  EXPECT_EQ(r->image_height, 480);
  EXPECT_LT(r->avg_reprojection_error_px, 0.5);
  int used = 0;
  for (const auto& v : r->views) used += v.used ? 1 : 0;
  EXPECT_GE(used, 10);
  // A plausible 640x480 webcam: focal length of the order of the image width, centre near the middle.
  EXPECT_GT(r->camera_matrix[0], 400);
  EXPECT_LT(r->camera_matrix[0], 700);
  EXPECT_NEAR(r->camera_matrix[2], 320, 40);
  EXPECT_NEAR(r->camera_matrix[5], 240, 40);
  EXPECT_EQ(r->distortion.size(), 5u);

  // The YAML is OpenCV's layout, read back by cv::FileStorage.
  const std::string path = (photos.dir / "camera.yaml").string();
  ASSERT_TRUE(write_file_atomically(path, format_camera_yaml(*r)).has_value());
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d, per_view;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  fs["per_view_reprojection_errors"] >> per_view;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 480);
  EXPECT_DOUBLE_EQ(static_cast<double>(fs["avg_reprojection_error"]), r->avg_reprojection_error_px);
  ASSERT_EQ(k.rows, 3);
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), r->camera_matrix[0]);
  EXPECT_EQ(d.total(), 5u);
  EXPECT_EQ(per_view.total(), static_cast<std::size_t>(used));
}

TEST(CameraCalibration, FixedAspectRatioAndRationalModel) {
  Photos photos;
  ASSERT_GE(photos.files.size(), 13u);
  CameraCalibrationOptions o;
  o.fix_aspect_ratio = true;
  o.distortion_coefficients = 8;
  auto r = calibrate_camera(photos.files, o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_DOUBLE_EQ(r->camera_matrix[0], r->camera_matrix[4]);
  EXPECT_EQ(r->distortion.size(), 8u);
  EXPECT_LT(r->avg_reprojection_error_px, 0.5);
}

TEST(CameraCalibration, ViewsWithoutTheBoardAreReportedAndLeftOut) {
  Photos photos;
  ASSERT_GE(photos.files.size(), 13u);
  std::vector<std::string> files(photos.files.begin(), photos.files.begin() + 5);
  files.push_back("/usr/share/doc/opencv-doc/examples/data/lena.jpg");
  if (!fs::exists(files.back())) files.back() = "/usr/share/doc/opencv-doc/examples/data/fruits.jpg";
  auto r = calibrate_camera(files, {});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->views.size(), 6u);
  EXPECT_FALSE(r->views.back().used);
  EXPECT_FALSE(r->views.back().note.empty());
}

// `left*.jpg` in opencv-doc's folder also matches left.jpg (612x459, a colour stereo photo, no
// board), and the shell sorts it first: the set must still calibrate on the 640x480 views, with
// that one left out and the reason noted, wherever it comes in the list.
TEST(CameraCalibration, OneImageOfAnotherSizeIsLeftOutNotTheSet) {
  Photos photos;
  ASSERT_GE(photos.files.size(), 13u);
  const fs::path odd_src = "/usr/share/doc/opencv-doc/examples/data/left.jpg";
  ASSERT_TRUE(fs::exists(odd_src)) << "install opencv-doc (scripts/setup-deps)";
  const fs::path odd = photos.dir / "left.jpg";
  fs::copy_file(odd_src, odd);
  for (const std::size_t at : {std::size_t{0}, std::size_t{6}, photos.files.size()}) {
    SCOPED_TRACE(at);
    std::vector<std::string> files = photos.files;
    files.insert(files.begin() + static_cast<std::ptrdiff_t>(at), odd.string());
    auto r = calibrate_camera(files, {});
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_EQ(r->image_width, 640);
    EXPECT_EQ(r->image_height, 480);
    ASSERT_EQ(r->views.size(), files.size());
    const CameraView& v = r->views[at];
    EXPECT_EQ(v.image, odd.string());
    EXPECT_FALSE(v.used);
    EXPECT_FALSE(v.found);
    EXPECT_NE(v.note.find("612x459"), std::string::npos) << v.note;
    int used = 0;
    for (const auto& w : r->views) used += w.used ? 1 : 0;
    EXPECT_GE(used, 10);
    EXPECT_LT(r->avg_reprojection_error_px, 0.5);
  }
}

// An image of the right size without the board is left out the same way, with its own reason.
TEST(CameraCalibration, AnImageWithoutTheBoardIsLeftOutWithItsReason) {
  Photos photos;
  ASSERT_GE(photos.files.size(), 13u);
  std::vector<std::string> files(photos.files.begin(), photos.files.begin() + 6);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  const std::string blank_path = (photos.dir / "blank.png").string();
  ASSERT_TRUE(cv::imwrite(blank_path, blank));
  files.insert(files.begin(), blank_path);
  auto r = calibrate_camera(files, {});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->views[0].used);
  EXPECT_NE(r->views[0].note.find("no 9x6 chessboard found"), std::string::npos) << r->views[0].note;
  int found = 0;
  for (std::size_t i = 1; i < files.size(); ++i) found += r->views[i].found ? 1 : 0;
  EXPECT_EQ(found, static_cast<int>(files.size()) - 1) << "the board views keep their size and are searched";
}

TEST(CameraCalibration, BadInput) {
  EXPECT_FALSE(calibrate_camera({"/nonexistent/a.jpg", "/nonexistent/b.jpg", "/nonexistent/c.jpg"}, {}).has_value());
  CameraCalibrationOptions o;
  o.distortion_coefficients = 6;
  auto r = calibrate_camera({"a", "b", "c"}, o);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().message, "the distortion model has 5 or 8 coefficients");
  EXPECT_FALSE(calibrate_camera({"a"}, {}).has_value());
}

}  // namespace
}  // namespace cdpr::calib
