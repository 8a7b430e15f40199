// Whole-path feasibility before a move starts: workspace margin, cable limits and tensions.
#include <cmath>
#include <cstdio>

#include "cdpr/control/trajectory_detail.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::control::trajectory_detail {

namespace {

std::string xy(const Eigen::Vector2d& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f) mm", p.x(), p.y());
  return buf;
}

// A target the robot may not go to: the limit, and where it could go instead.
std::string target_refusal(const RobotModel& model, const Eigen::Vector2d& p, const WorkspaceCheck& w) {
  std::string out = "the target " + w.reason;
  if (const auto near = nearest_feasible_pose(model, p)) out += "; the nearest allowed point is " + xy(*near);
  return out;
}

}  // namespace

Result<void> check_path_feasible(const RobotModel& model, const MotionConfig& motion, const Path& path) {
  const double total = path.length_mm();
  // The end first: a target outside is said as such, with the point to go to instead.
  if (const WorkspaceCheck end = check_pose_feasible(model, path.end_mm()); !end.ok) {
    return fail(target_refusal(model, path.end_mm(), end));
  }
  // Else the first point where the path leaves the workspace (bisected to the boundary, so
  // its own numbers sit at the limit: the limit is named in words).
  auto refuse = [&](const Eigen::Vector2d& p, double s, std::size_t piece, const WorkspaceCheck& w) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "the %s leaves the workspace at %s, %.3f of %.3f mm along it", path.name.c_str(),
                  xy(p).c_str(), s, total);
    std::string where = buf;
    if (!path.pieces.empty()) {
      where += " (piece " + std::to_string(piece + 1) + " of " + std::to_string(path.pieces.size()) +
               (path.pieces[piece].kind == PathPieceKind::line ? ", line)" : ", arc)");
    }
    if (w.limit == WorkspaceLimit::margin) {
      std::snprintf(buf, sizeof buf, ": there it enters the %.3f mm margin kept free along the anchor polygon's edge",
                    model.robot().workspace_margin_mm);
      return fail(where + buf);
    }
    return fail(where + ": " + w.reason);
  };
  if (path.pieces.empty()) {
    return {};  // a zero-length move: its end, checked above, is its start
  }
  double s0 = 0;
  for (std::size_t i = 0; i < path.pieces.size(); ++i) {
    const PathPiece& piece = path.pieces[i];
    const double len = piece.length_mm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / motion.feasibility_step_mm)));
    // Both ends of every piece are checked (so corners are), and evenly spaced points between.
    for (int k = (i == 0 ? 0 : 1); k <= n; ++k) {
      const double s = len * k / n;
      const Eigen::Vector2d p = piece.point(s);
      WorkspaceCheck w = check_pose_feasible(model, p);
      if (w.ok) continue;
      // Name the first infeasible point precisely: bisect between the last feasible sample
      // (the previous one, or the previous piece's end) and this one.
      double bad = s;
      if (!(i == 0 && k == 0)) {
        double good = len * (k - 1) / n;
        for (int it = 0; it < 16; ++it) {
          const double mid = 0.5 * (good + bad);
          const WorkspaceCheck wm = check_pose_feasible(model, piece.point(mid));
          if (wm.ok) {
            good = mid;
          } else {
            bad = mid;
            w = wm;
          }
        }
      }
      return refuse(piece.point(bad), s0 + bad, i, w);
    }
    s0 += len;
  }
  return {};
}

}  // namespace cdpr::control::trajectory_detail
