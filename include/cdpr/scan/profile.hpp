// One section's closed profile from the views' segments: each segment turned into the object
// frame (about its view's axis point, by minus its view angle), the overlapping parts merged by
// confidence along a reference outline, and the closed profile filtered with elliptic Fourier
// descriptors (Kuhl and Giardina) whose harmonic count is chosen from the data: the fewest
// harmonics whose residual is down to the noise the data itself shows, with no point further
// than the corner tolerance (so corners are not rounded off). Pure; any thread.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"

namespace cdpr::scan {

/// One view's points in the object frame (the section's coordinates), with their confidences.
struct ViewPoints {
  int view = 0;  ///< index of the view in the section (colours in the report)
  double angle_deg = 0;
  std::vector<Eigen::Vector2d> points_mm;
  std::vector<double> confidence;
};

/// Plane-frame points of a view -> object frame: R(-angle) (p - axis point).
std::vector<Eigen::Vector2d> to_object_frame(const std::vector<Eigen::Vector2d>& plane_mm,
                                             const Eigen::Vector2d& axis_mm, double angle_deg);

/// Elliptic Fourier descriptors of a closed curve: x(t) = a0 + sum a_n cos(2 pi n t) + b_n sin(..),
/// y likewise with c, d; t in [0, 1) along the curve's length.
struct EllipticFourier {
  double a0 = 0, c0 = 0;
  std::vector<double> a, b, c, d;  ///< index n - 1
  int harmonics() const { return static_cast<int>(a.size()); }
  Eigen::Vector2d at(double t) const;
  /// `n` points at even steps of t.
  std::vector<Eigen::Vector2d> sample(int n) const;
};

/// The descriptors of the closed polygon `pts` (the last point joins the first), up to `harmonics`.
/// `t_out` (optional) gets each point's curve parameter.
EllipticFourier fit_elliptic_fourier(const std::vector<Eigen::Vector2d>& pts, int harmonics,
                                     std::vector<double>* t_out = nullptr);

struct ProfileOptions {
  double bin_mm = 0.05;          ///< merged points: one per this much of the outline
  double reference_cell_mm = 0.25;
  double outlier_mm = 0.3;       ///< points further from the reference outline are dropped
  double corner_tolerance_mm = 0.03;  ///< no merged point further than this from the filtered profile
  /// The residual is down to the noise at this many times the estimate: neighbouring points'
  /// noise is correlated (blur, speckle grain), which the estimate from neighbours under-reads.
  double noise_factor = 1.2;
  int max_harmonics = 400;
  double sample_mm = 0.05;       ///< the filtered profile's point spacing
};

/// A section's profile: merged points (ordered counter-clockwise) and the filtered outline.
struct SectionProfile {
  std::vector<Eigen::Vector2d> merged;   ///< ordered, counter-clockwise
  std::vector<double> merged_weight;     ///< summed confidence per merged point
  EllipticFourier efd;
  std::vector<Eigen::Vector2d> profile;  ///< filtered outline, counter-clockwise, closed implicitly
  double noise_mm = 0;                   ///< the merged points' noise estimated from the data
  double residual_rms_mm = 0, residual_max_mm = 0;  ///< merged points to the filtered outline
  std::size_t raw_points = 0, outliers = 0;
  double area_mm2 = 0;
  Eigen::Vector2d centroid_mm = Eigen::Vector2d::Zero();
};

/// Merges and filters a section's views; an error when the points do not make a closed profile.
Result<SectionProfile> build_profile(const std::vector<ViewPoints>& views, const ProfileOptions& options = {});

/// Polygon area (positive counter-clockwise) and centroid.
double polygon_area(const std::vector<Eigen::Vector2d>& p);
Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& p);
/// Distance from q to the closed polygon's edges.
double distance_to_polygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& p);

}  // namespace cdpr::scan
