// The `robot:` and `drives:` config sections (geometry and drive train). Units in names.
#pragma once

#include <array>
#include <optional>

#include <Eigen/Core>

#include "cdpr/robot/cable_count.hpp"

namespace cdpr {

class YamlMap;


/// `robot:` world frame of DESIGN.md, millimetres, +y down (gravity along +y by default).
struct RobotConfig {
  /// Cable exit points (pulley centres when pulley_radius_mm > 0); cable i drives axis i.
  std::array<Eigen::Vector2d, kCables> anchors_mm{
      Eigen::Vector2d(0, 0), Eigen::Vector2d(940, 0), Eigen::Vector2d(940, 900), Eigen::Vector2d(0, 900)};
  /// Cable attachment points relative to the effector point (zero: point-to-point model).
  std::array<Eigen::Vector2d, kCables> platform_offsets_mm{
      Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  double pulley_radius_mm = 0.0;
  /// Pulley model only: direction (world frame, degrees, +y down) from each pulley centre toward
  /// where its cable comes from. Default: horizontally outward (motors beside the frame).
  std::array<double, kCables> pulley_inlet_deg{180.0, 0.0, 0.0, 180.0};
  /// Home pose; nullopt until resolved (default: x = half the upper pulley spacing, y = half height).
  std::optional<Eigen::Vector2d> home_mm;
  /// Workspace: distance kept from the anchor polygon's edges, and cable length limits.
  double workspace_margin_mm = 60.0;
  double cable_min_mm = 100.0;
  double cable_max_mm = 2000.0;
  /// External force on the platform (gravity of the platform for a vertical robot).
  Eigen::Vector2d external_force_N{0.0, 9.81};
  double tension_min_N = 5.0;
  double tension_max_N = 300.0;
};

/// `drives:` NEMA 23 steppers through a gearbox onto winding drums.
struct DrivesConfig {
  int full_steps_per_rev = 200;
  int microsteps = 16;
  double gear_ratio = 10.0;
  double drum_diameter_mm = 63.5;
  double cable_diameter_mm = 6.0;
  /// Winding diameter per drum (drum + cable by default); a calibrated parameter.
  std::optional<std::array<double, kCables>> effective_diameter_mm;
  /// Cable lengths at motor position 0; nullopt = the lengths at home (board powered up at home).
  std::optional<std::array<double, kCables>> length_at_zero_steps_mm;
  /// +1: positive steps pay cable out.
  std::array<int, kCables> direction{1, 1, 1, 1};
};

/// Reads the keys present in `m` into `out` (keys absent keep their current value).
/// `main_file` = true for the main config (required keys enforced), false for a calibration file.
void parse_robot_section(YamlMap& m, RobotConfig& out, bool main_file);
void parse_drives_section(YamlMap& m, DrivesConfig& out);
/// Cross-checks and fills derived defaults (home, effective diameters). Throws ConfigError.
void finalize_robot_config(RobotConfig& robot, DrivesConfig& drives, const std::string& file);

}  // namespace cdpr
