// Workspace checks: is a pose one the robot may be commanded to? Pure, any thread.
#pragma once

#include <optional>
#include <string>

#include <Eigen/Core>

#include "cdpr/robot/robot_model.hpp"
#include "cdpr/robot/tensions.hpp"

namespace cdpr {

/// Which limit a pose breaks (the first one checked, in this order).
enum class WorkspaceLimit { none, not_finite, margin, cable_length, tension };

struct WorkspaceCheck {
  bool ok = true;
  /// Empty when ok; else a one-line reason naming the pose and the limit.
  std::string reason;
  WorkspaceLimit limit = WorkspaceLimit::none;
};

/// Inside the anchor polygon by at least robot.workspace_margin_mm, and every cable within
/// [cable_min_mm, cable_max_mm]. Does not check tensions (see check_pose_feasible).
WorkspaceCheck check_pose_geometry(const RobotModel& model, const Eigen::Vector2d& pose_mm);

/// check_pose_geometry plus a feasible tension distribution for robot.external_force_N.
WorkspaceCheck check_pose_feasible(const RobotModel& model, const Eigen::Vector2d& pose_mm);

/// Signed distance from the pose to the nearest edge of the anchor polygon (positive inside).
double distance_inside_anchor_polygon_mm(const RobotModel& model, const Eigen::Vector2d& pose_mm);

/// The pose nearest to `pose_mm` that check_pose_feasible accepts, to suggest instead of a
/// refused target: the closest point of the anchor polygon shrunk by the margin (exact, for the
/// convex frames of planar cable robots); where cable lengths or tensions limit the region too
/// (near the corners), the nearest point of its boundary found along rays from the centre (to
/// within half a millimetre). nullopt when the anchors are not convex or none is found.
std::optional<Eigen::Vector2d> nearest_feasible_pose(const RobotModel& model, const Eigen::Vector2d& pose_mm);

}  // namespace cdpr
