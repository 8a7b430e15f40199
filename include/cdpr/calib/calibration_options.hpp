// The `calibration:` config section: how geometry calibration weighs its data and the quality
// gates a result must pass before it may be applied. Start-up code only (any thread).
#pragma once

#include <string>

namespace cdpr {

class YamlMap;

struct CalibrationConfig {
  /// auto | camera | steps_only. auto: camera mode when any sample has a camera position.
  std::string mode = "auto";
  /// 1-sigma of a camera position (per axis) when the samples file has no sigma columns, mm.
  double camera_sigma_mm = 0.5;
  /// 1-sigma of a cable length from the steps (slack, stretch, step loss), mm.
  double cable_sigma_mm = 0.05;
  /// How a cable's length from the steps relates to its span (anchor to attachment) at the pose:
  /// rigid: equal (a two-sided residual of cable_sigma_mm; right when the lengths are consistent,
  /// as when the robot is commanded through a nearly right model). spring: each cable is a
  /// one-sided spring of cable_stiffness_N_per_mm, slack (paid out too far) carries nothing, taut
  /// stretches by tension / stiffness, and the pose is where the taut cables balance
  /// robot.external_force_N; the residual is that force balance in mm of stretch, of 1-sigma
  /// cable_sigma_mm. Needs the camera (4 cables give 2 equations per pose, not 4).
  std::string cable_model = "rigid";
  /// Stiffness of every cable for cable_model spring, N/mm.
  double cable_stiffness_N_per_mm = 500.0;
  /// Cauchy loss scale, in sigmas of the normalised residuals.
  double robust_loss_scale = 3.0;
  /// A sample whose normalised residual exceeds this (sigmas) is rejected and listed by row.
  double outlier_threshold_sigma = 5.0;
  /// Estimate robot.pulley_radius_mm too (needs pulley_radius_mm > 0 in the robot section).
  bool fit_pulley_radius = false;
  int max_iterations = 200;
  // Quality gates: a result failing one is reported with reasons and not written by default.
  int min_samples = 20;              ///< samples kept after rejection
  double min_spread_fraction = 0.5;  ///< kept poses must span this fraction of the workspace in x and y
  double max_rms_mm = 0.5;           ///< RMS of the kept residuals (cable and camera), mm
  double max_residual_mm = 2.0;      ///< largest kept residual, mm
  double max_rejected_fraction = 0.25;
  /// Candidate spacing of `cdpr calibrate plan`, mm.
  double plan_grid_mm = 20.0;
  /// What the daemon does with the drift monitor's self-calibration: report (in the drift status
  /// only) or apply (at the next rest, written like a calibration).
  std::string self_calibration = "report";
};

void parse_calibration_section(YamlMap& m, CalibrationConfig& out);

}  // namespace cdpr
