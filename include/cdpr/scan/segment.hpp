// One view's profile segment: the trace's kept points mapped into the laser plane (mm), with
// their confidences, and the geometric circle fit used by the calibration cylinder. Pure; any
// thread.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/trace.hpp"

namespace cdpr::scan {

struct Segment {
  std::vector<Eigen::Vector2d> points_mm;  ///< plane frame, in image-column order
  std::vector<double> confidence;
};

/// The segment of one image; an error when fewer than `min_points` points survive the trimming
/// ("no trace").
Result<Segment> plane_segment(const PlaneView& image, const PlaneCalibration& plane, const TraceOptions& options = {},
                              std::size_t min_points = 30);

/// A circle fitted by geometric distance (Gauss-Newton from the algebraic fit), with the
/// standard errors of its parameters from the residuals.
struct CircleFit {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius = 0;
  double sigma_cx = 0, sigma_cy = 0, sigma_r = 0;
  double rms = 0;
  std::size_t n = 0;
};

/// Weighted geometric circle fit (weights: e.g. the points' confidences; empty = all 1).
Result<CircleFit> fit_circle(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& weights = {});

}  // namespace cdpr::scan
