// Pinhole camera with OpenCV's lens distortion (k1 k2 p1 p2 k3) looking at the robot's plane,
// for the scene renderer: projects world points (mm, DESIGN.md world frame; z != 0 for the
// effector plane offset) to pixels (OpenCV convention: origin at the centre of the top-left
// pixel) exactly as cv::projectPoints does. Immutable after creation; any thread.
#pragma once

#include <array>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"

namespace cdpr::sim {

/// Intrinsics in OpenCV's layout; distortion = {k1, k2, p1, p2, k3}.
struct CameraIntrinsics {
  double fx_px = 1450.0;
  double fy_px = 1450.0;
  double cx_px = 959.5;
  double cy_px = 539.5;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};
  int width_px = 1920;
  int height_px = 1080;

  bool has_distortion() const;
};

/// Where the camera is: it looks at target_mm from distance_mm along its optical axis. With all
/// angles zero it is fronto-parallel (camera x = world x, camera y = world y, looking along +z).
/// The camera is turned by Rx(tilt_x) * Ry(tilt_y) * Rz(roll) (world-to-camera), degrees.
struct CameraPlacement {
  Eigen::Vector3d target_mm{470.0, 450.0, 0.0};
  double distance_mm = 1450.0;
  double tilt_x_deg = 0.0;
  double tilt_y_deg = 0.0;
  double roll_deg = 0.0;
};

class CameraModel {
 public:
  /// Validates the numbers (positive focal lengths and distance, finite values, sizes > 0).
  static Result<CameraModel> create(const CameraIntrinsics& intrinsics, const CameraPlacement& placement);
  /// World-to-camera pose as OpenCV's rvec (Rodrigues) and tvec (mm).
  static Result<CameraModel> from_pose(const CameraIntrinsics& intrinsics, const Eigen::Vector3d& rvec,
                                       const Eigen::Vector3d& tvec_mm);

  /// Pixel of a world point (through the distortion); the point must be in front of the camera.
  Eigen::Vector2d project(const Eigen::Vector3d& world_mm) const;
  /// Depth of a world point along the optical axis, mm (> 0: in front of the camera).
  double depth_mm(const Eigen::Vector3d& world_mm) const;
  /// Pixels per mm on the plane z = plane_z_mm near the image centre (a scale hint).
  double scale_px_per_mm(double plane_z_mm = 0.0) const;

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation_mm() const { return translation_mm_; }
  /// The rotation as a Rodrigues vector (OpenCV's rvec).
  Eigen::Vector3d rvec() const;

 private:
  CameraIntrinsics intrinsics_;
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_mm_ = Eigen::Vector3d::Zero();
};

}  // namespace cdpr::sim
