#include "cdpr/robot/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace cdpr {

namespace {
std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}
}  // namespace

double distance_inside_anchor_polygon_mm(const RobotModel& model, const Eigen::Vector2d& p) {
  const auto& a = model.robot().anchors_mm;
  // Orientation of the polygon decides which side of each edge is inside.
  double area2 = 0;
  for (int i = 0; i < kCables; ++i) {
    const auto& u = a[i];
    const auto& v = a[(i + 1) % kCables];
    area2 += u.x() * v.y() - v.x() * u.y();
  }
  const double orient = area2 > 0 ? 1.0 : -1.0;
  double d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d e = a[(i + 1) % kCables] - a[i];
    const Eigen::Vector2d q = p - a[i];
    const double cross = e.x() * q.y() - e.y() * q.x();
    d = std::min(d, orient * cross / e.norm());
  }
  return d;
}

WorkspaceCheck check_pose_geometry(const RobotModel& model, const Eigen::Vector2d& p) {
  if (!p.allFinite()) return {false, "pose is not a finite number", WorkspaceLimit::not_finite};
  const double inside = distance_inside_anchor_polygon_mm(model, p);
  const double margin = model.robot().workspace_margin_mm;
  if (inside < margin) {
    // Worded so that the two numbers never read as a contradiction ("60 mm from the edge,
    // margin 60 mm"): outside the polygon, or within the band kept free along its edges.
    const std::string where = fmt("(%.3f, %.3f) mm is ", p.x(), p.y());
    const std::string why = inside < 0 ? fmt("beyond the anchor polygon's edge by %.3f mm (the workspace ends %.3f mm inside it)", -inside, margin)
                                       : fmt("%.3f mm from the anchor polygon's edge, in the %.3f mm margin kept free along it", inside, margin);
    return {false, where + "outside the workspace: " + why, WorkspaceLimit::margin};
  }
  const CableLengths l = model.lengths_mm(p);
  for (int i = 0; i < kCables; ++i) {
    if (l[i] < model.robot().cable_min_mm || l[i] > model.robot().cable_max_mm) {
      return {false,
              fmt("(%.3f, %.3f) mm is outside the workspace: cable ", p.x(), p.y()) + std::to_string(i + 1) +
                  fmt(" would be %.3f mm, outside [%.3f, %.3f] mm", l[i], model.robot().cable_min_mm,
                      model.robot().cable_max_mm),
              WorkspaceLimit::cable_length};
    }
  }
  return {};
}

WorkspaceCheck check_pose_feasible(const RobotModel& model, const Eigen::Vector2d& p) {
  WorkspaceCheck w = check_pose_geometry(model, p);
  if (!w.ok) return w;
  const TensionResult t = distribute_tensions(model, p);
  if (!t.feasible) return {false, fmt("(%.3f, %.3f) mm cannot be held: ", p.x(), p.y()) + t.reason, WorkspaceLimit::tension};
  return {};
}

namespace {

// The anchor polygon shrunk by `margin`: each edge moved inwards, consecutive ones intersected.
// Empty when the polygon is not convex or the margin swallows it.
std::vector<Eigen::Vector2d> inner_polygon(const RobotModel& model, double margin) {
  const auto& a = model.robot().anchors_mm;
  double area2 = 0;
  for (int i = 0; i < kCables; ++i) area2 += a[i].x() * a[(i + 1) % kCables].y() - a[(i + 1) % kCables].x() * a[i].y();
  const double orient = area2 > 0 ? 1.0 : -1.0;
  std::vector<Eigen::Vector2d> normal, point;
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d e = a[(i + 1) % kCables] - a[i];
    if (e.norm() <= 0) return {};
    const Eigen::Vector2d n = orient * Eigen::Vector2d(-e.y(), e.x()) / e.norm();  // inward
    normal.push_back(n);
    point.push_back(a[i] + margin * n);
  }
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < kCables; ++i) {
    const int j = (i + 1) % kCables;
    // Lines i and j: n . x = n . point (Cramer's rule).
    const Eigen::Vector2d& ni = normal[i];
    const Eigen::Vector2d& nj = normal[j];
    const double det = ni.x() * nj.y() - ni.y() * nj.x();
    if (std::abs(det) < 1e-12) return {};
    const double ci = ni.dot(point[i]), cj = nj.dot(point[j]);
    out.emplace_back((ci * nj.y() - cj * ni.y()) / det, (ni.x() * cj - nj.x() * ci) / det);
  }
  for (int i = 0; i < kCables; ++i) {  // convex, same orientation as the anchors
    const Eigen::Vector2d e = out[(i + 1) % kCables] - out[i], f = out[(i + 2) % kCables] - out[(i + 1) % kCables];
    if (orient * (e.x() * f.y() - e.y() * f.x()) <= 0) return {};
  }
  return out;
}

Eigen::Vector2d closest_on_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return a + t * d;
}

}  // namespace

namespace {

// How far from `c` (feasible) along unit direction u the poses stay feasible, to 1e-3 mm: the
// boundary of the feasible region along that ray (it is star-shaped about its centre).
double feasible_reach_mm(const RobotModel& model, const Eigen::Vector2d& c, const Eigen::Vector2d& u, double max_mm) {
  if (check_pose_feasible(model, c + max_mm * u).ok) return max_mm;
  double lo = 0, hi = max_mm;
  while (hi - lo > 1e-3) {
    const double mid = 0.5 * (lo + hi);
    (check_pose_feasible(model, c + mid * u).ok ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

std::optional<Eigen::Vector2d> nearest_feasible_pose(const RobotModel& model, const Eigen::Vector2d& p) {
  if (!p.allFinite()) return std::nullopt;
  if (check_pose_feasible(model, p).ok) return p;
  // A hair inside the margin, so the suggestion itself passes the check when typed back in.
  const std::vector<Eigen::Vector2d> inner = inner_polygon(model, model.robot().workspace_margin_mm + 0.01);
  if (inner.empty()) return std::nullopt;
  Eigen::Vector2d projected = p;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d q = closest_on_segment(p, inner[i], inner[(i + 1) % kCables]);
    if ((q - p).squaredNorm() < best_d2) projected = q, best_d2 = (q - p).squaredNorm();
  }
  // Only the margin limits there: the projection is the nearest pose (the region is convex).
  if (check_pose_feasible(model, projected).ok) return projected;
  // Cable lengths or tensions limit it too (near the corners): the nearest point of the feasible
  // region's boundary, searched along rays from the centre, 2 degrees apart, then finer around
  // the best. Only for a refused target; a few thousand checks.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& v : inner) centre += v / kCables;
  if (!check_pose_feasible(model, centre).ok) return std::nullopt;
  double max_mm = 0;
  for (const auto& v : inner) max_mm = std::max(max_mm, (v - centre).norm());
  std::optional<Eigen::Vector2d> best;
  double best_angle = 0;
  best_d2 = std::numeric_limits<double>::infinity();
  auto try_angle = [&](double a) {
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    // 0.01 mm back from the boundary, as above: the rounded suggestion is allowed too.
    const Eigen::Vector2d q = centre + std::max(0.0, feasible_reach_mm(model, centre, u, max_mm) - 0.01) * u;
    if ((q - p).squaredNorm() < best_d2) best = q, best_d2 = (q - p).squaredNorm(), best_angle = a;
  };
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (int k = 0; k < 180; ++k) try_angle(2.0 * k * kDeg);
  // Finer around the best, twice: the nearest point often sits on a kink of the boundary
  // (where the margin meets a tension limit), where the distance changes to first order.
  // The boundary between two coarse rays can hold a second local minimum: the first refinement
  // spans two coarse steps on each side.
  for (double step_deg : {0.05, 0.002}) {
    const double around = best_angle;
    const int n = step_deg > 0.01 ? 80 : 40;
    for (int k = -n; k <= n; ++k) try_angle(around + step_deg * k * kDeg);
  }
  return best;
}
}  // namespace cdpr
