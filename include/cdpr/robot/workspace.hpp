// Workspace checks: is a pose one the robot may be commanded to? Pure, any thread.
#pragma once

#include <string>

#include <Eigen/Core>

#include "cdpr/robot/robot_model.hpp"
#include "cdpr/robot/tensions.hpp"

namespace cdpr {

struct WorkspaceCheck {
  bool ok = true;
  /// Empty when ok; else a one-line reason naming the limit.
  std::string reason;
};

/// Inside the anchor polygon by at least robot.workspace_margin_mm, and every cable within
/// [cable_min_mm, cable_max_mm]. Does not check tensions (see check_pose_feasible).
WorkspaceCheck check_pose_geometry(const RobotModel& model, const Eigen::Vector2d& pose_mm);

/// check_pose_geometry plus a feasible tension distribution for robot.external_force_N.
WorkspaceCheck check_pose_feasible(const RobotModel& model, const Eigen::Vector2d& pose_mm);

/// Signed distance from the pose to the nearest edge of the anchor polygon (positive inside).
double distance_inside_anchor_polygon_mm(const RobotModel& model, const Eigen::Vector2d& pose_mm);

}  // namespace cdpr
