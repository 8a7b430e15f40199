#include "cdpr/control/servo_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_servo_section(YamlMap& m, ServoConfig& out) {
  m.read("homing_tolerance_mm", out.homing_tolerance_mm, Range{0.001, 100});
  m.read("homing_max_iterations", out.homing_max_iterations, Range{1, 100});
  m.read("frames_per_measurement", out.frames_per_measurement, Range{1, 300});
  m.read("path_gain", out.path_gain, Range{0.0, 1.0});
  if (m.has("path_gain") && out.path_gain <= 0.0) m.fail("path_gain", "must be greater than 0");
  m.read("outlier_gate_mm", out.outlier_gate_mm, Range{0.01, 1000});
  m.read("max_correction_mm", out.max_correction_mm, Range{0.0, 1000});
  m.read("lost_timeout_s", out.lost_timeout_s, Range{0.01, 3600});
  m.read("settle_s", out.settle_s, Range{0.0, 60});
  m.read("settle_tolerance_sigma", out.settle_tolerance_sigma, Range{0.0, 100});
  m.read("measurement_sigma_mm", out.measurement_sigma_mm, Range{0.0, 10});
  m.read("calibration_poses", out.calibration_poses, Range{4, 1000});
  m.read("calibration_slack_mm", out.calibration_slack_mm, Range{0, 500});
  m.read("calibration_pull_mm", out.calibration_pull_mm, Range{0, 100});
  m.read("calibration_cable_speed_mm_s", out.calibration_cable_speed_mm_s, Range{0, 10000});
  m.read("calibration_travel_speed_mm_s", out.calibration_travel_speed_mm_s, Range{0, 10000});
  m.finish();
}

}  // namespace cdpr
