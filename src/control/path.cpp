// Path geometry (lines, arcs) and the shapes built from them.
#include "cdpr/control/path.hpp"

#include <algorithm>
#include <cmath>

#include "cdpr/core/units.hpp"

namespace cdpr::control {

namespace {

constexpr double kSamePointMm = 1e-9;

Eigen::Vector2d on_circle(const Eigen::Vector2d& c, double r, double a) {
  return c + r * Eigen::Vector2d(std::cos(a), std::sin(a));
}

double sweep_sign(const PathPiece& p) { return p.sweep_rad >= 0 ? 1.0 : -1.0; }

PathPiece line_piece(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  PathPiece p;
  p.kind = PathPieceKind::line;
  p.start_mm = a;
  p.end_mm = b;
  return p;
}

}  // namespace

double PathPiece::length_mm() const {
  if (kind == PathPieceKind::line) return (end_mm - start_mm).norm();
  return radius_mm * std::abs(sweep_rad);
}

Eigen::Vector2d PathPiece::point(double s_mm) const {
  const double len = length_mm();
  if (s_mm <= 0) return start_mm;
  if (s_mm >= len) return end_mm;
  if (kind == PathPieceKind::line) return start_mm + (end_mm - start_mm) * (s_mm / len);
  return on_circle(center_mm, radius_mm, start_rad + sweep_sign(*this) * s_mm / radius_mm);
}

Eigen::Vector2d PathPiece::tangent(double s_mm) const {
  if (kind == PathPieceKind::line) {
    const double len = length_mm();
    return len > 0 ? Eigen::Vector2d((end_mm - start_mm) / len) : Eigen::Vector2d(1, 0);
  }
  const double a = start_rad + sweep_sign(*this) * std::clamp(s_mm, 0.0, length_mm()) / radius_mm;
  return sweep_sign(*this) * Eigen::Vector2d(-std::sin(a), std::cos(a));
}

double PathPiece::distance_mm(const Eigen::Vector2d& p, double s0_mm, double s1_mm) const {
  const double len = length_mm();
  s0_mm = std::clamp(s0_mm, 0.0, len);
  s1_mm = std::clamp(s1_mm, s0_mm, len);
  if (kind == PathPieceKind::line) {
    if (len <= 0) return (p - start_mm).norm();
    const Eigen::Vector2d u = (end_mm - start_mm) / len;
    const double s = std::clamp((p - start_mm).dot(u), s0_mm, s1_mm);
    return (p - (start_mm + u * s)).norm();
  }
  // Angular position of p along the arc, measured in the direction of travel from the start.
  const Eigen::Vector2d d = p - center_mm;
  const double phi = std::atan2(d.y(), d.x());
  double along = sweep_sign(*this) * (phi - start_rad);
  along = std::fmod(along, 2.0 * kPi);
  if (along < 0) along += 2.0 * kPi;
  const double s = along * radius_mm;
  if (s >= s0_mm && s <= s1_mm) return std::abs(d.norm() - radius_mm);
  // Outside the angular range of the part: the closest point is one of its ends.
  return std::min((p - point(s0_mm)).norm(), (p - point(s1_mm)).norm());
}

double Path::length_mm() const {
  double sum = 0;
  for (const auto& p : pieces) sum += p.length_mm();
  return sum;
}

Eigen::Vector2d Path::end_mm() const { return pieces.empty() ? start_mm : pieces.back().end_mm; }

Path::Location Path::locate(double s_mm) const {
  Location loc;
  if (pieces.empty()) return loc;
  double s = std::max(s_mm, 0.0);
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const double len = pieces[i].length_mm();
    if (s <= len || i + 1 == pieces.size()) {
      loc.piece = i;
      loc.s_mm = std::min(s, len);
      return loc;
    }
    s -= len;
  }
  return loc;
}

Eigen::Vector2d Path::point(double s_mm) const {
  if (pieces.empty()) return start_mm;
  const Location loc = locate(s_mm);
  return pieces[loc.piece].point(loc.s_mm);
}

Path make_line(const Eigen::Vector2d& a_mm, const Eigen::Vector2d& b_mm) {
  Path path;
  path.name = "line";
  path.start_mm = a_mm;
  if ((b_mm - a_mm).norm() > kSamePointMm) path.pieces.push_back(line_piece(a_mm, b_mm));
  return path;
}

Result<Path> make_circle(const Eigen::Vector2d& center_mm, double radius_mm, double start_rad, double sweep_rad) {
  if (!center_mm.allFinite() || !std::isfinite(radius_mm) || !std::isfinite(start_rad) || !std::isfinite(sweep_rad)) {
    return fail("circle: centre, radius and angles must be finite numbers");
  }
  if (radius_mm <= 0) return fail("circle: radius must be positive, got " + std::to_string(radius_mm) + " mm");
  if (sweep_rad == 0) return fail("circle: sweep angle must not be zero");
  PathPiece arc;
  arc.kind = PathPieceKind::arc;
  arc.center_mm = center_mm;
  arc.radius_mm = radius_mm;
  arc.start_rad = start_rad;
  arc.sweep_rad = sweep_rad;
  arc.start_mm = on_circle(center_mm, radius_mm, start_rad);
  arc.end_mm = on_circle(center_mm, radius_mm, start_rad + sweep_rad);
  // A full turn ends exactly where it started (cos/sin of start + 2 pi differ in the last bits).
  if (std::abs(std::abs(sweep_rad) - 2.0 * kPi) < 1e-12) arc.end_mm = arc.start_mm;
  Path path;
  path.name = "circle";
  path.start_mm = arc.start_mm;
  path.pieces.push_back(arc);
  return path;
}

Result<Path> make_square(const Eigen::Vector2d& center_mm, double side_mm, double rotation_rad) {
  if (!center_mm.allFinite() || !std::isfinite(side_mm) || !std::isfinite(rotation_rad)) {
    return fail("square: centre, side and rotation must be finite numbers");
  }
  if (side_mm <= 0) return fail("square: side must be positive, got " + std::to_string(side_mm) + " mm");
  const double h = side_mm / 2.0;
  const double c = std::cos(rotation_rad);
  const double s = std::sin(rotation_rad);
  auto corner = [&](double x, double y) {
    return Eigen::Vector2d(center_mm + Eigen::Vector2d(c * x - s * y, s * x + c * y));
  };
  std::vector<Eigen::Vector2d> pts{corner(-h, -h), corner(h, -h), corner(h, h), corner(-h, h), corner(-h, -h)};
  auto path = make_polyline(pts);
  if (!path) return path;
  path->name = "square";
  return path;
}

Result<Path> make_polyline(const std::vector<Eigen::Vector2d>& points_mm) {
  std::vector<Eigen::Vector2d> pts;
  for (std::size_t i = 0; i < points_mm.size(); ++i) {
    if (!points_mm[i].allFinite()) return fail("polyline: point " + std::to_string(i + 1) + " is not finite");
    if (pts.empty() || (points_mm[i] - pts.back()).norm() > kSamePointMm) pts.push_back(points_mm[i]);
  }
  if (pts.size() < 2) return fail("polyline: needs at least 2 distinct points, got " + std::to_string(pts.size()));
  Path path;
  path.name = "polyline";
  path.start_mm = pts.front();
  for (std::size_t i = 1; i < pts.size(); ++i) path.pieces.push_back(line_piece(pts[i - 1], pts[i]));
  return path;
}

Path with_approach(const Eigen::Vector2d& from_mm, const Path& path) {
  Path out = path;
  if ((path.start_mm - from_mm).norm() > kSamePointMm) {
    out.start_mm = from_mm;
    out.pieces.insert(out.pieces.begin(), line_piece(from_mm, path.start_mm));
  }
  return out;
}

}  // namespace cdpr::control
