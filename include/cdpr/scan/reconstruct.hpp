// The scan's reconstruction: every image's trace into the laser plane (the plane calibration),
// into the object frame (its view's axis point from the calibration cylinder, turned back by its
// view angle), the views of one section merged and filtered into its closed profile, and the
// sections stacked at their offsets along the axis. Pure; the images are given in memory; the
// traces are extracted on up to `threads` threads.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/scan/axis_calibration.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/profile.hpp"
#include "cdpr/scan/trace.hpp"

namespace cdpr::scan {

/// One image of the scan with its plan row.
struct ScanImage {
  PlaneView image;
  PlanEntry entry;
};

struct ReconstructOptions {
  TraceOptions trace;
  ProfileOptions profile;
  std::size_t min_points = 30;  ///< fewer confident trace points: the view has no trace (an error)
  int threads = 2;
};

struct ReconstructedSection {
  double offset_mm = 0;
  std::vector<std::string> images;
  std::vector<ViewPoints> views;  ///< object frame, in the plan's order
  SectionProfile profile;
};

struct Reconstruction {
  std::vector<ReconstructedSection> sections;  ///< by increasing offset
  /// The sections' centroids fitted by a line c(z) = axis_at0 + z axis_slope: a shear between
  /// sections shows as a slope (mm per mm); `axis_drift_mm` is the line's travel over the length.
  Eigen::Vector2d axis_at0 = Eigen::Vector2d::Zero(), axis_slope = Eigen::Vector2d::Zero();
  double axis_drift_mm = 0;
};

/// Errors name the image (no trace) or the section (no closed profile).
Result<Reconstruction> reconstruct_scan(const std::vector<ScanImage>& images, const PlaneCalibration& plane,
                                        const AxisCalibration& axis, const ReconstructOptions& options = {});

/// A least-squares line through (z_k, c_k); a single point gives slope 0.
void fit_axis_line(const std::vector<double>& z, const std::vector<Eigen::Vector2d>& c, Eigen::Vector2d& at0,
                   Eigen::Vector2d& slope);

}  // namespace cdpr::scan
