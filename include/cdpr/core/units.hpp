// Physical constants and unit conversions. Names carry units (DESIGN.md); code uses radians,
// user-facing config and output use degrees only where labelled `_deg`.
#pragma once

#include <numbers>

namespace cdpr {

inline constexpr double kPi = std::numbers::pi;

constexpr double deg_to_rad(double deg) { return deg * kPi / 180.0; }
constexpr double rad_to_deg(double rad) { return rad * 180.0 / kPi; }

}  // namespace cdpr
