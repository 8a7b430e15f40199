#include "cdpr/control/motion_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_motion_section(YamlMap& m, MotionConfig& out) {
  // Lower bounds are strictly positive where a zero would make planning impossible (division by
  // the limit, or infinitely many segments); the upper bounds only catch unit mistakes.
  m.read("max_speed_mm_s", out.max_speed_mm_s, Range{1e-3, 1e5});
  m.read("max_accel_mm_s2", out.max_accel_mm_s2, Range{1e-3, 1e7});
  m.read("max_cable_speed_mm_s", out.max_cable_speed_mm_s, Range{1e-3, 1e5});
  m.read("deviation_tolerance_mm", out.deviation_tolerance_mm, Range{1e-3, 100});
  m.read("max_segment_time_s", out.max_segment_time_s, Range{1e-3, 60});
  m.read("corner_speed_jump_mm_s", out.corner_speed_jump_mm_s, Range{0, 1e5});
  m.read("corner_stop_angle_deg", out.corner_stop_angle_deg, Range{0, 180});
  m.read("feasibility_step_mm", out.feasibility_step_mm, Range{1e-3, 100});
  m.finish();
}

}  // namespace cdpr
