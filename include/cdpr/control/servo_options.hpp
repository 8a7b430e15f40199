// The `servo:` config section: camera-in-the-loop homing and the visual correction of paths
// (control/homing.hpp, control/visual_servo.hpp). Millimetres and seconds; start-up only.
#pragma once

namespace cdpr {

class YamlMap;

struct ServoConfig {
  /// Homing ends when the camera-measured error is at most this, mm (the paper reached 0.22 mm).
  double homing_tolerance_mm = 0.1;
  /// Homing gives up (a result, not a crash) after this many measure-and-correct iterations.
  int homing_max_iterations = 8;
  /// Frames averaged per homing/calibration measurement.
  int frames_per_measurement = 5;
  /// Fraction of the measured path error corrected per camera frame during a path, (0, 1].
  double path_gain = 0.3;
  /// A measurement further than this from where the effector should be is ignored (a
  /// mis-detection, not a robot error), mm.
  double outlier_gate_mm = 10.0;
  /// The correction never exceeds this, mm (a bad model must fault, not be chased).
  double max_correction_mm = 25.0;
  /// Landmarks lost for longer than this while moving is a fault, s.
  double lost_timeout_s = 1.0;
  /// Frames taken after this wait count for a measurement in any case (cable vibration), s.
  double settle_s = 0.3;
  /// Settle detection: frames taken since the move ended count before settle_s once each lies
  /// within this many of its own sigmas of their mean (the robot has stopped); 0 = off (the
  /// fixed wait only).
  double settle_tolerance_sigma = 3.0;
  /// With settle detection: a measurement ends when its mean's 1-sigma (frame sigma / sqrt(n))
  /// is at most this, with at least 3 frames and at most frames_per_measurement, mm.
  double measurement_sigma_mm = 0.015;
  /// Poses visited by the `calibrate` command (calib/pose_planner.hpp).
  int calibration_poses = 30;
  /// > 0: at every calibration pose the `calibrate` command also pays the lower cables (anchors
  /// below the anchors' mean height) out by this much, so the robot hangs on the upper two with
  /// the others known slack, and records that as a sample of its own; mm, 0 = off. A model that
  /// is off commands lengths no geometry explains; hanging samples are exactly explained.
  double calibration_slack_mm = 0;
  /// With calibration_slack_mm: each pose's second sample has the lower cables wound in by this
  /// much beyond the model (taut, so the fit sees them), mm; 0 = at the model's lengths.
  double calibration_pull_mm = 0;
  /// Cable speed of the moves into and out of those states, mm/s (at most
  /// motion.max_cable_speed_mm_s); 0 = a quarter of motion.max_cable_speed_mm_s.
  double calibration_cable_speed_mm_s = 0;
  /// Cartesian speed of the `calibrate` command's travel between poses, mm/s; the planner keeps
  /// every cable within motion.max_cable_speed_mm_s in any case; 0 = motion.max_speed_mm_s.
  double calibration_travel_speed_mm_s = 0;
};

void parse_servo_section(YamlMap& m, ServoConfig& out);

}  // namespace cdpr
