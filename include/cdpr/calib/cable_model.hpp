// Cable length as a template over the scalar type, so Ceres can differentiate it automatically
// (T = ceres::Jet) while T = double reproduces RobotModel / cable_geometry() (tested to agree).
// Millimetres and radians; pure, any thread, no allocation. No Ceres include: only std math,
// found for Jets by argument-dependent lookup.
#pragma once

#include <cmath>
#include <numbers>
#include <type_traits>

namespace cdpr::calib {

namespace detail {
inline double value_of(double v) { return v; }
template <class J>
auto value_of(const J& j) -> decltype(value_of(j.a)) {
  return value_of(j.a);
}
}  // namespace detail

/// Length from a cable's exit point (pulley centre when radius > 0) to its attachment point.
/// `inlet_x/y`: unit vector from the pulley centre toward where the cable comes from (see
/// cable_geometry.hpp). An attachment inside the pulley gives the centre distance (never NaN).
template <class T>
T cable_length_mm(const T& anchor_x, const T& anchor_y, const T& radius, double inlet_x, double inlet_y,
                  const T& attach_x, const T& attach_y) {
  using std::acos;
  using std::atan2;
  using std::sqrt;
  const T vx = attach_x - anchor_x;
  const T vy = attach_y - anchor_y;
  const T d = sqrt(vx * vx + vy * vy);
  if (radius <= 0.0 || d <= radius) return d;
  constexpr double kPi = std::numbers::pi;
  // Same construction as cable_geometry(): wrap on the inside of the bend, leave tangentially.
  const double in_x = -inlet_x;
  const double in_y = -inlet_y;
  const T turn = in_x * vy - in_y * vx;
  const double s = turn >= 0.0 ? 1.0 : -1.0;
  const double phi_in = std::atan2(inlet_y, inlet_x);
  const double theta_in = phi_in + s * 0.5 * kPi;
  const T alpha = acos(radius / d);
  const T phi_p = atan2(vy, vx);
  const T theta_out = phi_p - s * alpha;
  T wrap = s * (theta_out - theta_in);
  if constexpr (std::is_same_v<T, double>) {
    wrap = std::fmod(wrap, 2.0 * kPi);
  } else {
    // fmod on the value only: the derivative of wrap is unchanged by whole turns.
    const double w = detail::value_of(wrap);
    wrap = wrap - (w - std::fmod(w, 2.0 * kPi));
  }
  if (wrap < 0.0) wrap = wrap + 2.0 * kPi;
  const T free_mm = sqrt(d * d - radius * radius);
  return radius * wrap + free_mm;
}

/// Unit direction in which the cable's length grows when its attachment point moves (d length /
/// d attach): from the anchor (point model) or from the tangent point on the pulley (the wrap's
/// change cancels the free segment's turn) toward the attachment. The tension pulls the platform
/// along minus this. Same construction as cable_length_mm().
template <class T>
void cable_direction(const T& anchor_x, const T& anchor_y, const T& radius, double inlet_x, double inlet_y,
                     const T& attach_x, const T& attach_y, T& ux, T& uy) {
  using std::acos;
  using std::atan2;
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T vx = attach_x - anchor_x;
  const T vy = attach_y - anchor_y;
  const T d = sqrt(vx * vx + vy * vy);
  if (radius <= 0.0 || d <= radius) {
    ux = vx / d;
    uy = vy / d;
    return;
  }
  const T turn = -inlet_x * vy + inlet_y * vx;
  const double s = turn >= 0.0 ? 1.0 : -1.0;
  const T theta_out = atan2(vy, vx) - s * acos(radius / d);
  const T fx = attach_x - (anchor_x + radius * cos(theta_out));
  const T fy = attach_y - (anchor_y + radius * sin(theta_out));
  const T free_mm = sqrt(d * d - radius * radius);
  ux = fx / free_mm;
  uy = fy / free_mm;
}

/// Cable length the motor position says: L0 + direction * steps * pi * D / (full steps * microsteps * gear).
template <class T>
T cable_length_from_steps_mm(const T& length_at_zero_mm, const T& effective_diameter_mm, double steps,
                             int direction, double steps_per_drum_rev) {
  return length_at_zero_mm +
         (static_cast<double>(direction) * steps * std::numbers::pi / steps_per_drum_rev) * effective_diameter_mm;
}

}  // namespace cdpr::calib
