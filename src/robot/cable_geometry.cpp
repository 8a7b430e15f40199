#include "cdpr/robot/cable_geometry.hpp"

#include <cmath>

#include "cdpr/core/units.hpp"

namespace cdpr {

CableGeometry cable_geometry(const Eigen::Vector2d& c, double r, const Eigen::Vector2d& inlet,
                             const Eigen::Vector2d& p) {
  CableGeometry g;
  const Eigen::Vector2d v = p - c;
  const double d = v.norm();
  if (r <= 0.0) {
    g.length_mm = d;
    g.leave_point_mm = c;
    g.valid = d > 0.0;
    g.gradient = g.valid ? Eigen::Vector2d(v / d) : Eigen::Vector2d::Zero();
    return g;
  }
  if (d <= r) {
    g.valid = false;
    g.length_mm = 0;
    g.leave_point_mm = c;
    return g;
  }
  // Travel direction into the pulley is -inlet; the cable bends toward the side the attachment
  // point lies on, and the pulley sits on the inside of that bend.
  const Eigen::Vector2d in_travel = -inlet;
  const double turn = in_travel.x() * v.y() - in_travel.y() * v.x();
  const double s = turn >= 0 ? 1.0 : -1.0;  // +1: angle increasing around the pulley
  const double phi_in = std::atan2(inlet.y(), inlet.x());
  const double theta_in = phi_in + s * 0.5 * kPi;  // tangent point of a cable from infinity
  const double alpha = std::acos(r / d);
  const double phi_p = std::atan2(v.y(), v.x());
  const double theta_out = phi_p - s * alpha;
  double wrap = s * (theta_out - theta_in);
  wrap = std::fmod(wrap, 2.0 * kPi);
  if (wrap < 0) wrap += 2.0 * kPi;
  const Eigen::Vector2d t = c + r * Eigen::Vector2d(std::cos(theta_out), std::sin(theta_out));
  const double free_mm = std::sqrt(d * d - r * r);
  g.length_mm = r * wrap + free_mm;
  g.leave_point_mm = t;
  g.wrap_rad = wrap;
  g.gradient = (p - t) / free_mm;
  return g;
}

}  // namespace cdpr
