// The `motion:` config section: limits and tolerances of planned trajectories (control/
// trajectory.hpp). Millimetres and seconds in the world frame; read at start-up only.
#pragma once

namespace cdpr {

class YamlMap;

struct MotionConfig {
  /// Cartesian speed limit of the effector along the path, mm/s.
  double max_speed_mm_s = 100.0;
  /// Cartesian acceleration limit (magnitude: tangential and centripetal together), mm/s^2.
  double max_accel_mm_s2 = 500.0;
  /// Speed limit of every cable (|dL/dt|), mm/s.
  double max_cable_speed_mm_s = 150.0;
  /// How far the Cartesian path executed between two segment ends (a straight line in cable
  /// space, targets on the step grid) may leave the intended path, mm.
  double deviation_tolerance_mm = 0.05;
  /// Longest planned duration of one cable-space segment (resolution of the speed profile the
  /// board sees), s.
  double max_segment_time_s = 0.02;
  /// Largest jump of the velocity vector allowed at a corner of a polyline, mm/s (like grbl's
  /// junction deviation or a classic "jerk" setting). 0 = stop at every corner.
  double corner_speed_jump_mm_s = 2.0;
  /// Corners turning by this angle or more always stop, deg.
  double corner_stop_angle_deg = 45.0;
  /// Spacing of the workspace/tension feasibility checks along a path, mm.
  double feasibility_step_mm = 1.0;
};

/// Reads the keys present in `m` into `out`; throws ConfigError naming file:line: motion.key.
void parse_motion_section(YamlMap& m, MotionConfig& out);

}  // namespace cdpr
