// Whole-path feasibility before a move starts: workspace margin, cable limits and tensions.
#include <cmath>
#include <cstdio>

#include "cdpr/control/trajectory_detail.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::trajectory_detail {

Result<void> check_path_feasible(const RobotModel& model, const MotionConfig& motion, const Path& path) {
  const double total = path.length_mm();
  auto refuse = [&](const Eigen::Vector2d& p, double s, std::size_t piece, const std::string& why) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s refused: pose (%.3f, %.3f) mm at %.3f of %.3f mm along the path",
                  path.name.c_str(), p.x(), p.y(), s, total);
    std::string where = buf;
    if (!path.pieces.empty()) {
      where += " (piece " + std::to_string(piece + 1) + " of " + std::to_string(path.pieces.size()) +
               (path.pieces[piece].kind == PathPieceKind::line ? ", line)" : ", arc)");
    }
    return fail(where + " is not feasible: " + why);
  };
  if (path.pieces.empty()) {
    const WorkspaceCheck w = check_pose_feasible(model, path.start_mm);
    if (!w.ok) return refuse(path.start_mm, 0.0, 0, w.reason);
    return {};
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
      return refuse(piece.point(bad), s0 + bad, i, w.reason);
    }
    s0 += len;
  }
  return {};
}

}  // namespace cdpr::trajectory_detail
