// Geometric paths in the plane (world frame, millimetres): lines and circular arcs joined end to
// end, and the shapes built from them (point-to-point line, circle, square, polyline from a CSV
// file). Pure geometry, no timing: control/trajectory.hpp adds the speed profile and turns a path
// into cable-space segments. Building paths allocates (start-up / command handling, not the
// control loop); the const queries never allocate and are safe from any thread.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::control {

enum class PathPieceKind { line, arc };

/// One smooth piece of a path, parameterised by arc length s in [0, length_mm()].
struct PathPiece {
  PathPieceKind kind = PathPieceKind::line;
  Eigen::Vector2d start_mm = Eigen::Vector2d::Zero();  ///< first point (both kinds)
  Eigen::Vector2d end_mm = Eigen::Vector2d::Zero();    ///< last point (both kinds)
  // Arc only: centre, radius, angle of start_mm seen from the centre, and signed sweep
  // (positive = increasing angle, i.e. from +x toward +y, which is clockwise on screen as +y is down).
  Eigen::Vector2d center_mm = Eigen::Vector2d::Zero();
  double radius_mm = 0;
  double start_rad = 0;
  double sweep_rad = 0;

  double length_mm() const;
  Eigen::Vector2d point(double s_mm) const;    ///< clamped to the piece
  Eigen::Vector2d tangent(double s_mm) const;  ///< unit direction of travel
  /// Closest point of the piece's part [s0_mm, s1_mm] to p: its distance, mm.
  double distance_mm(const Eigen::Vector2d& p, double s0_mm, double s1_mm) const;
};

struct Path {
  Eigen::Vector2d start_mm = Eigen::Vector2d::Zero();
  std::vector<PathPiece> pieces;  ///< empty: stay at start_mm (a zero-length move)

  double length_mm() const;
  Eigen::Vector2d end_mm() const;
  /// Where arc length s (from the path start) lies: piece index and s within it (clamped).
  struct Location {
    std::size_t piece = 0;
    double s_mm = 0;
  };
  Location locate(double s_mm) const;
  Eigen::Vector2d point(double s_mm) const;
  /// A one-word name for messages: "line", "circle", "square", "polyline", "move".
  std::string name = "path";
};

/// Straight line from a to b (a == b gives an empty path that stays at a).
Path make_line(const Eigen::Vector2d& a_mm, const Eigen::Vector2d& b_mm);
/// Circle (or arc) around center: starts at center + r (cos start, sin start) and sweeps
/// sweep_rad (2 pi = one full turn, the sign picks the direction). Fails on r <= 0 or sweep 0.
Result<Path> make_circle(const Eigen::Vector2d& center_mm, double radius_mm, double start_rad = 0.0,
                         double sweep_rad = 2.0 * 3.14159265358979323846);
/// Axis-aligned square (rotated by rotation_rad about its centre), starting and ending at the
/// corner with the smallest x and y, first edge toward +x. Fails on side <= 0.
Result<Path> make_square(const Eigen::Vector2d& center_mm, double side_mm, double rotation_rad = 0.0);
/// Polyline through the points; consecutive duplicates (closer than 1e-9 mm) are dropped.
/// Fails on fewer than 2 distinct points or a non-finite coordinate.
Result<Path> make_polyline(const std::vector<Eigen::Vector2d>& points_mm);
/// The same path with a straight line from `from_mm` to its start put in front (nothing added
/// when from_mm already is the start): how a shape is reached from the current pose.
Path with_approach(const Eigen::Vector2d& from_mm, const Path& path);

/// Polyline CSV: a header line `x_mm,y_mm`, then one `x,y` row per point (blank lines and
/// surrounding spaces allowed). Errors name the file, the 1-based line and the column, e.g.
/// "path.csv:7: column y_mm: expected a number, got 'abc'".
Result<std::vector<Eigen::Vector2d>> parse_polyline_csv(const std::string& text, const std::string& name);
Result<std::vector<Eigen::Vector2d>> read_polyline_csv(const std::string& file);

}  // namespace cdpr::control
