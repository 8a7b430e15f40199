// Self-calibration from the drift monitor: when the monitor names a changed parameter, the
// recursive estimate it already holds (the change since its settled reference, fitted for that
// parameter group alone over every observation since) gives the corrected model, with the same
// kind of verdict as a geometry calibration: usable or not, and why. Pure; any thread.
#pragma once

#include <optional>
#include <string>

#include "cdpr/calib/drift_monitor.hpp"
#include "cdpr/calib/geometry_calibration.hpp"

namespace cdpr::calib {

/// A model with one drift parameter group changed: `first_parameter` indexes the monitor's
/// parameters (0-3 zero lengths in mm, 4-7 drum diameters in %, 8-15 anchors x/y in mm),
/// `dimension` 1 or 2 components of `change`. Camera parameters are not the model's: an error.
Result<RobotModel> with_parameter_change(const RobotModel& model, int first_parameter, const Eigen::Vector2d& change,
                                         int dimension);

struct SelfCalibration {
  bool usable = false;
  std::string message;              ///< one line: what it changes, or why it cannot
  std::optional<RobotModel> model;  ///< the corrected model when usable
  DriftParameter changed;           ///< the parameter group it changes
};

/// Limits on what a self-calibration may change.
struct SelfCalibrationOptions {
  /// The change's 1-sigma may be at most this fraction of the change itself.
  double max_relative_sigma = 0.25;
  /// The robot parameter changed must explain at least this fraction of what the best-named
  /// parameter explains (chi-square), else the camera is taken to have moved.
  double min_explained_fraction = 0.99;
  /// Larger changes are not corrected in passing (something broke: recalibrate).
  double max_length_change_mm = 5.0;
  double max_diameter_change_percent = 1.0;
  double max_anchor_change_mm = 5.0;
};

/// The self-calibration the monitor's current report supports: the best-named robot parameter
/// group's change applied to the monitor's model. Parameters that move the pose alike where the
/// robot rested (a zero length, the opposite cable's, an anchor along the cable) are told apart
/// only by rests spread over the workspace: the correction is right where the robot works. Not
/// usable while the verdict is fine, when the camera explains the change clearly better than
/// any robot parameter, or when the change is not determined well enough.
SelfCalibration self_calibration(const DriftMonitor& monitor, const SelfCalibrationOptions& options = {});

/// A usable self-calibration as a geometry calibration result (the calibration file, the
/// CDPR_CALIBRATION message): the corrected geometry, mode "self-calibration", the previous
/// calibration's 1-sigma (zeros when none) with the changed parameters' own.
GeometryCalibration as_geometry_calibration(const SelfCalibration& self, const std::optional<GeometrySigma>& previous);

}  // namespace cdpr::calib
