// Geometry of one cable: from its pulley (or exit point) to its attachment on the platform.
// Pure math, millimetres, any thread, no allocation.
//
// Point model (radius 0): length = |attach - exit point|.
// Pulley model (radius r > 0): the cable arrives at the pulley from the direction `inlet`
// (a unit vector from the pulley centre toward where the cable comes from, e.g. the motor),
// wraps around the pulley on the inside of its bend and leaves tangentially toward the
// attachment point. length = r * wrap_angle + free segment; with r = 0 both terms reduce
// exactly to the point model. The part of the cable before the inlet tangent point is
// constant and belongs to the length at zero steps.
#pragma once

#include <Eigen/Core>

namespace cdpr {

struct CableGeometry {
  double length_mm = 0;
  /// d length / d attachment point: unit vector from the leaving point toward the attachment.
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
  /// Where the cable leaves the pulley (the exit point itself for the point model).
  Eigen::Vector2d leave_point_mm = Eigen::Vector2d::Zero();
  double wrap_rad = 0;
  /// False when the attachment point is inside the pulley or on the exit point itself.
  bool valid = true;
};

CableGeometry cable_geometry(const Eigen::Vector2d& pulley_center_mm, double radius_mm,
                             const Eigen::Vector2d& inlet_unit, const Eigen::Vector2d& attach_mm);

}  // namespace cdpr
