// Camera intrinsics and lens distortion as OpenCV's calibration has them, and the distortion
// model itself (k1 k2 p1 p2 [k3 [k4 k5 k6]]) in both directions, in pixels. The camera file is
// read by calib/camera_file.hpp. distort/undistort are pure, allocation-free and callable from
// any thread.
#pragma once

#include <array>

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

}  // namespace cdpr::vision
