// Where to move the robot for a geometry calibration: greedy D-optimal selection, from a grid
// of feasible poses, of the N poses that maximise the determinant of the geometry information
// (poses eliminated, as the solver does), predicted at the configured geometry. Millimetres.
// Pure computation; any thread.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/calib/calibration_options.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib {

/// Information matrix of the geometry parameters (order of geometry_parameter_names(), steps-only
/// mode without the four gauge entries) that samples at `poses_mm` would give, poses eliminated.
Eigen::MatrixXd geometry_information(const RobotModel& model, const CalibrationConfig& cal,
                                     const std::vector<Eigen::Vector2d>& poses_mm, bool steps_only);

/// Predicted 1-sigma of every geometry parameter (same order); empty when singular.
std::vector<double> predicted_sigmas(const RobotModel& model, const CalibrationConfig& cal,
                                     const std::vector<Eigen::Vector2d>& poses_mm, bool steps_only);

/// Feasible candidate poses: a grid of calibration.plan_grid_mm over the workspace, each
/// passing check_pose_feasible().
std::vector<Eigen::Vector2d> candidate_poses(const RobotModel& model, double grid_mm);

/// `count` distinct poses chosen greedily for the largest log det of the information.
Result<std::vector<Eigen::Vector2d>> plan_calibration_poses(const RobotModel& model, const CalibrationConfig& cal,
                                                            int count, bool steps_only);

/// `count` poses for checking a calibration where it never measured: uniformly random over the
/// workspace (seeded, so a check can be repeated at the same poses), each feasible with the
/// same room as a calibration candidate, and at least a quarter of calibration.plan_grid_mm
/// away from every grid point the calibration planner chooses from (so whatever model plans a
/// calibration, none of these poses is one of its poses). In visiting order from `from`.
Result<std::vector<Eigen::Vector2d>> plan_verification_poses(const RobotModel& model, const CalibrationConfig& cal,
                                                             int count, unsigned seed, const Eigen::Vector2d& from);

/// Length of the polyline from -> poses... -> to, mm.
double travel_mm(const Eigen::Vector2d& from, const std::vector<Eigen::Vector2d>& poses, const Eigen::Vector2d& to);

/// The same poses in a visiting order with short travel from `from` through all of them to
/// `to`: nearest neighbour first, then 2-opt (reversing a stretch of the order while that
/// shortens it). The planner picks poses for what they tell the fit, not in an order to drive
/// them; the set is unchanged.
std::vector<Eigen::Vector2d> order_for_travel(std::vector<Eigen::Vector2d> poses, const Eigen::Vector2d& from,
                                              const Eigen::Vector2d& to);

}  // namespace cdpr::calib
