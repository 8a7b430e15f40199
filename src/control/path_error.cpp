// Cross-track path error of measured points (see the header).
#include "cdpr/control/path_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace cdpr::control {

namespace {

// Closest point of one piece; mirrors PathPiece::distance_mm (which only returns the distance),
// because the report also needs where on the path the point is closest (to exaggerate errors).
Eigen::Vector2d closest_on_piece(const PathPiece& piece, const Eigen::Vector2d& p) {
  const double len = piece.length_mm();
  if (piece.kind == PathPieceKind::line) {
    if (len <= 0) return piece.start_mm;
    const Eigen::Vector2d u = (piece.end_mm - piece.start_mm) / len;
    return piece.start_mm + u * std::clamp((p - piece.start_mm).dot(u), 0.0, len);
  }
  const Eigen::Vector2d d = p - piece.center_mm;
  const double sign = piece.sweep_rad >= 0 ? 1.0 : -1.0;
  double along = std::fmod(sign * (std::atan2(d.y(), d.x()) - piece.start_rad), 2.0 * std::numbers::pi);
  if (along < 0) along += 2.0 * std::numbers::pi;
  const double s = along * piece.radius_mm;
  if (s <= len) return piece.point(s);
  const Eigen::Vector2d a = piece.start_mm, b = piece.end_mm;
  return (p - a).squaredNorm() <= (p - b).squaredNorm() ? a : b;
}

}  // namespace

ClosestPoint closest_point(const Path& path, const Eigen::Vector2d& p_mm) {
  ClosestPoint best;
  best.point_mm = path.start_mm;
  best.distance_mm = (p_mm - path.start_mm).norm();
  double best_sq = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < path.pieces.size(); ++i) {
    const Eigen::Vector2d q = closest_on_piece(path.pieces[i], p_mm);
    const double sq = (p_mm - q).squaredNorm();
    if (sq < best_sq) {
      best_sq = sq;
      best.point_mm = q;
      best.distance_mm = std::sqrt(sq);
      best.piece = i;
    }
  }
  return best;
}

PathErrorStats summarize_distances(std::vector<double> distance_mm) {
  PathErrorStats st;
  st.count = distance_mm.size();
  double sum = 0, sum_sq = 0;
  for (double d : distance_mm) {
    sum += d;
    sum_sq += d * d;
    st.max_mm = std::max(st.max_mm, d);
  }
  if (st.count > 0) {
    const double n = static_cast<double>(st.count);
    st.mean_mm = sum / n;
    st.rms_mm = std::sqrt(sum_sq / n);
  }
  st.distance_mm = std::move(distance_mm);
  return st;
}

PathErrorStats path_error(const Path& path, std::span<const Eigen::Vector2d> points_mm) {
  std::vector<double> d;
  d.reserve(points_mm.size());
  for (const auto& p : points_mm) d.push_back(closest_point(path, p).distance_mm);
  return summarize_distances(std::move(d));
}

}  // namespace cdpr::control
