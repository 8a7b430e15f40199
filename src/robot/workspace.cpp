#include "cdpr/robot/workspace.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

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
  if (!p.allFinite()) return {false, "pose is not a finite number"};
  const double inside = distance_inside_anchor_polygon_mm(model, p);
  const double margin = model.robot().workspace_margin_mm;
  if (inside < margin) {
    return {false, fmt("pose (%.3f, %.3f) mm is outside the workspace: %.3f mm from the anchor polygon's edge",
                       p.x(), p.y(), inside) +
                       fmt(" (margin %.3f mm)", margin)};
  }
  const CableLengths l = model.lengths_mm(p);
  for (int i = 0; i < kCables; ++i) {
    if (l[i] < model.robot().cable_min_mm || l[i] > model.robot().cable_max_mm) {
      return {false, "outside the workspace: cable " + std::to_string(i + 1) +
                         fmt(" length %.3f mm is outside [%.3f, %.3f] mm", l[i], model.robot().cable_min_mm,
                             model.robot().cable_max_mm)};
    }
  }
  return {};
}

WorkspaceCheck check_pose_feasible(const RobotModel& model, const Eigen::Vector2d& p) {
  WorkspaceCheck w = check_pose_geometry(model, p);
  if (!w.ok) return w;
  const TensionResult t = distribute_tensions(model, p);
  if (!t.feasible) return {false, t.reason};
  return {};
}

}  // namespace cdpr
