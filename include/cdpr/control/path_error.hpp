// Path error: how far measured effector positions are from a desired Path (control/path.hpp),
// the number the demo, `cdpr report paths` and the integration test print and check. For every
// point, the distance to the closest point of the whole path (all pieces, not the point the
// trajectory was at when it was measured: a cross-track error, which is what "the circle was
// drawn within 0.3 mm" means; a timing lag along the path is not counted).
// Units: millimetres, world frame. Pure computation, no I/O; any thread.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "cdpr/control/path.hpp"

namespace cdpr::control {

/// The closest point of `path` to a point, and its distance.
struct ClosestPoint {
  Eigen::Vector2d point_mm = Eigen::Vector2d::Zero();
  double distance_mm = 0;
  std::size_t piece = 0;  ///< index into path.pieces (0 for an empty path)
};

/// Closest point on the whole path (an empty path is the point start_mm).
ClosestPoint closest_point(const Path& path, const Eigen::Vector2d& p_mm);

struct PathErrorStats {
  std::size_t count = 0;  ///< points measured
  double rms_mm = 0;      ///< root mean square of the distances (0 when count is 0)
  double max_mm = 0;
  double mean_mm = 0;
  std::vector<double> distance_mm;  ///< per point, in input order
};

/// Distance of every point to `path`, with RMS, max and mean. No points: count 0, all zero.
PathErrorStats path_error(const Path& path, std::span<const Eigen::Vector2d> points_mm);

/// RMS / max / mean over already computed distances (pooling several runs).
PathErrorStats summarize_distances(std::vector<double> distance_mm);

}  // namespace cdpr::control
