// Camera intrinsics and lens distortion as OpenCV's calibration writes them (FileStorage YAML:
// camera_matrix, distortion_coefficients, image_width, image_height), and the distortion model
// itself (k1 k2 p1 p2 [k3 [k4 k5 k6]]) in both directions, in pixels. Loading is start-up code;
// distort/undistort are pure, allocation-free and callable from any thread.
#pragma once

#include <array>
#include <string>

#include "cdpr/core/result.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision {

struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 8> dist{};  ///< k1 k2 p1 p2 k3 k4 k5 k6 (missing ones zero)
  int width = 0;                 ///< image size the intrinsics belong to, px
  int height = 0;

  /// Distorted pixel -> ideal pinhole pixel (same camera matrix).
  Point2 undistort(Point2 px) const;
  /// Ideal pinhole pixel -> distorted pixel.
  Point2 distort(Point2 px) const;
  /// Ideal pixel -> normalised image coordinates (x/z, y/z).
  Point2 normalized(Point2 px) const { return {(px.x - cx) / fx, (px.y - cy) / fy}; }
  bool has_distortion() const;
};

/// Reads an OpenCV YAML/XML camera file; a missing file, missing key or bad value is an error
/// naming the file. Thin-prism and tilt coefficients (more than 8) are refused.
Result<CameraIntrinsics> load_camera_intrinsics(const std::string& path);

}  // namespace cdpr::vision
