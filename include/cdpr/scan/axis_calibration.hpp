// The calibration cylinder: with the same views as the scan, each view's segment gives a circle
// (geometric fit with its uncertainty) whose centre is where the rotation axis crosses the
// laser plane in that view, and whose radius checks the plane calibration: f_cyl = R_true /
// R_measured should be 1 within its uncertainty (reported, never applied). Text in and out.
#pragma once

#include <string>
#include <vector>

#include "cdpr/core/result.hpp"
#include "cdpr/scan/segment.hpp"

namespace cdpr::scan {

struct AxisView {
  std::string image;
  double angle_deg = 0;
  double offset_mm = 0;
  CircleFit fit;
};

struct AxisCalibration {
  double radius_true_mm = 0;
  double radius_mm = 0;          ///< inverse-variance weighted mean over the views
  double radius_std_mm = 0;      ///< spread of the views' radii (sample standard deviation)
  double radius_se_mm = 0;       ///< standard error of radius_mm
  double f_cyl = 1, f_cyl_sigma = 0;
  Eigen::Vector2d centre_mm = Eigen::Vector2d::Zero();  ///< mean centre over the views
  std::vector<AxisView> views;

  /// The axis point for a view angle: the mean of the views at that angle (within 0.5 deg),
  /// else the mean centre.
  Eigen::Vector2d centre_for(double angle_deg) const;
};

/// Combines per-view circle fits; needs >= 1 view.
Result<AxisCalibration> combine_axis_views(std::vector<AxisView> views, double radius_true_mm);

std::string format_axis_yaml(const AxisCalibration& a);
Result<AxisCalibration> parse_axis_yaml(const std::string& text);

}  // namespace cdpr::scan
