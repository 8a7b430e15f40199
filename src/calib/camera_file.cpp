#include "cdpr/calib/camera_file.hpp"

#include <cmath>
#include <filesystem>

#include <opencv2/core.hpp>

namespace cdpr::calib {

Result<vision::CameraIntrinsics> load_camera_intrinsics(const std::string& path) {
  if (!std::filesystem::exists(path)) return fail(path + ": camera file not found");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) return fail(path + ": cannot read camera file");
  } catch (const cv::Exception& e) {
    return fail(path + ": not an OpenCV YAML/XML camera file");
  }
  vision::CameraIntrinsics c;
  cv::Mat k, d;
  try {
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
    if (!fs["image_width"].empty()) fs["image_width"] >> c.width;
    if (!fs["image_height"].empty()) fs["image_height"] >> c.height;
  } catch (const cv::Exception&) {
    return fail(path + ": malformed camera_matrix or distortion_coefficients");
  }
  if (k.empty() || k.rows != 3 || k.cols != 3) return fail(path + ": camera_matrix: expected a 3x3 matrix");
  k.convertTo(k, CV_64F);
  c.fx = k.at<double>(0, 0);
  c.fy = k.at<double>(1, 1);
  c.cx = k.at<double>(0, 2);
  c.cy = k.at<double>(1, 2);
  if (!(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.cx) || !std::isfinite(c.cy) || !std::isfinite(c.fx) ||
      !std::isfinite(c.fy)) {
    return fail(path + ": camera_matrix: focal lengths must be positive and finite");
  }
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    const int n = static_cast<int>(d.total());
    if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
      return fail(path + ": distortion_coefficients: expected 4, 5, 8, 12 or 14 values, got " + std::to_string(n));
    }
    const double* v = d.ptr<double>();
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(v[i])) return fail(path + ": distortion_coefficients: values must be finite");
      if (i < 8) {
        c.dist[static_cast<std::size_t>(i)] = v[i];
      } else if (v[i] != 0) {
        return fail(path + ": distortion_coefficients: thin-prism/tilt terms are not supported");
      }
    }
  }
  if (c.width < 0 || c.height < 0) return fail(path + ": image_width/image_height must be positive");
  return c;
}

}  // namespace cdpr::calib
