#include "cdpr/sim/camera_model.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "cdpr/core/units.hpp"

namespace cdpr::sim {

bool CameraIntrinsics::has_distortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

namespace {

Result<void> check_intrinsics(const CameraIntrinsics& k) {
  if (!(std::isfinite(k.fx_px) && std::isfinite(k.fy_px) && k.fx_px > 0 && k.fy_px > 0)) {
    return fail("camera focal lengths must be finite and positive");
  }
  if (!(std::isfinite(k.cx_px) && std::isfinite(k.cy_px))) return fail("camera principal point must be finite");
  for (double d : k.distortion) {
    if (!std::isfinite(d)) return fail("camera distortion coefficients must be finite");
  }
  if (k.width_px <= 0 || k.height_px <= 0 || k.width_px > 16384 || k.height_px > 16384) {
    return fail("camera image size must be between 1 and 16384 px");
  }
  return {};
}

}  // namespace

Result<CameraModel> CameraModel::from_pose(const CameraIntrinsics& intrinsics, const Eigen::Vector3d& rvec,
                                           const Eigen::Vector3d& tvec_mm) {
  if (auto ok = check_intrinsics(intrinsics); !ok) return std::unexpected(ok.error());
  if (!rvec.allFinite() || !tvec_mm.allFinite()) return fail("camera pose must be finite");
  CameraModel m;
  m.intrinsics_ = intrinsics;
  const double theta = rvec.norm();
  // Same formula as cv::Rodrigues, so projections agree with cv::projectPoints to rounding.
  m.rotation_ = theta < 1e-300 ? Eigen::Matrix3d::Identity()
                               : Eigen::AngleAxisd(theta, rvec / theta).toRotationMatrix();
  m.translation_mm_ = tvec_mm;
  return m;
}

Result<CameraModel> CameraModel::create(const CameraIntrinsics& intrinsics, const CameraPlacement& p) {
  if (!p.target_mm.allFinite() || !std::isfinite(p.distance_mm) || p.distance_mm <= 0) {
    return fail("camera target must be finite and distance_mm positive");
  }
  if (!std::isfinite(p.tilt_x_deg) || !std::isfinite(p.tilt_y_deg) || !std::isfinite(p.roll_deg) ||
      std::abs(p.tilt_x_deg) >= 80 || std::abs(p.tilt_y_deg) >= 80) {
    return fail("camera tilt angles must be finite and below 80 degrees");
  }
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(deg_to_rad(p.tilt_x_deg), Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(deg_to_rad(p.tilt_y_deg), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(deg_to_rad(p.roll_deg), Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  // The optical axis (camera +z) in world coordinates is the third row of R; the camera
  // centre sits distance_mm behind the target along it.
  const Eigen::Vector3d axis = r.row(2).transpose();
  const Eigen::Vector3d centre = p.target_mm - p.distance_mm * axis;
  const Eigen::AngleAxisd aa(r);
  return from_pose(intrinsics, aa.angle() * aa.axis(), -r * centre);
}

Eigen::Vector3d CameraModel::rvec() const {
  const Eigen::AngleAxisd aa(rotation_);
  return aa.angle() * aa.axis();
}

double CameraModel::depth_mm(const Eigen::Vector3d& world_mm) const {
  return rotation_.row(2).dot(world_mm) + translation_mm_.z();
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& world_mm) const {
  // cv::projectPoints, term by term (modules/calib3d/src/calibration.cpp, cvProjectPoints2Internal).
  const Eigen::Vector3d c = rotation_ * world_mm + translation_mm_;
  const double z = c.z() != 0.0 ? 1.0 / c.z() : 1.0;
  const double x = c.x() * z;
  const double y = c.y() * z;
  const auto& d = intrinsics_.distortion;
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double r6 = r4 * r2;
  const double a1 = 2 * x * y;
  const double a2 = r2 + 2 * x * x;
  const double a3 = r2 + 2 * y * y;
  const double cdist = 1 + d[0] * r2 + d[1] * r4 + d[4] * r6;
  const double xd = x * cdist + d[2] * a1 + d[3] * a2;
  const double yd = y * cdist + d[2] * a3 + d[3] * a1;
  return {xd * intrinsics_.fx_px + intrinsics_.cx_px, yd * intrinsics_.fy_px + intrinsics_.cy_px};
}

double CameraModel::scale_px_per_mm(double plane_z_mm) const {
  // Along the world x axis through the point the camera looks at on that plane.
  const Eigen::Vector3d axis = rotation_.row(2).transpose();
  const Eigen::Vector3d centre = -rotation_.transpose() * translation_mm_;
  const double s = (plane_z_mm - centre.z()) / axis.z();
  const Eigen::Vector3d on_plane = centre + s * axis;
  const Eigen::Vector2d a = project(on_plane - Eigen::Vector3d(0.5, 0, 0));
  const Eigen::Vector2d b = project(on_plane + Eigen::Vector3d(0.5, 0, 0));
  return (b - a).norm();
}

}  // namespace cdpr::sim
