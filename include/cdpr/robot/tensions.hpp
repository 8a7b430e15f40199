// Cable tension distribution: four cables hold a two-DOF platform against an external force.
// Pure, any thread, no allocation.
//
// Equilibrium: sum_i t_i u_i + f = 0, with u_i the unit vector from the attachment toward the
// cable's leaving point, tension_min <= t_i <= tension_max. With 4 cables and 2 DOF the
// solutions form a 2-D family; we return the one closest to the middle of the tension range
// (the best margin to both limits), found exactly: the optimum of a convex quadratic over a
// polygon is the unconstrained optimum, or on an edge, or at a vertex. No solution in the
// limits is a result (feasible = false), not an error.
#pragma once

#include <string>

#include <Eigen/Core>

#include "cdpr/robot/robot_model.hpp"

namespace cdpr {

struct TensionResult {
  bool feasible = false;
  Eigen::Vector4d tensions_N = Eigen::Vector4d::Zero();
  std::string reason;  ///< why not feasible (empty when feasible)
};

TensionResult distribute_tensions(const RobotModel& model, const Eigen::Vector2d& pose_mm,
                                  const Eigen::Vector2d& external_force_N);

/// Uses the model's configured external force.
inline TensionResult distribute_tensions(const RobotModel& model, const Eigen::Vector2d& pose_mm) {
  return distribute_tensions(model, pose_mm, model.robot().external_force_N);
}

}  // namespace cdpr
