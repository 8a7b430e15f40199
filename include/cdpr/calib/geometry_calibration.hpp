// Geometry calibration of the cable robot with Ceres (errors in variables): the four anchors,
// each cable's length at zero steps, each drum's effective winding diameter, optionally the
// pulley radius, and the unknown true pose of every sample, from motor steps and (optionally)
// camera positions. Millimetres, world frame of DESIGN.md. Pure computation, no I/O: call from
// any one thread (a solve takes tens of milliseconds, not for the control loop).
//
// Modes: camera (everything observable in the world frame) and steps_only (self-calibration
// from the redundancy of four cables for two DOF). Steps only cannot see where the robot is,
// how it is turned, or how large it is: the gauge is fixed with anchor 1 at the origin and
// anchor 2 on the x axis at its configured distance, and the result says so in `undetermined`.
//
// Structurally impossible input (too few samples for the unknowns, all samples at one pose,
// non-finite numbers) is an Error; anything else is a GeometryCalibration whose `usable` flag
// and `reasons` say whether it passed the quality gates (the Ceres way: a summary, no throw).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/calib/calibration_options.hpp"
#include "cdpr/calib/samples.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_options.hpp"

namespace cdpr::calib {

/// 1-sigma of every estimated value, same names as the config (fixed gauge values have 0).
struct GeometrySigma {
  std::array<Eigen::Vector2d, kCables> anchors_mm{};
  std::array<double, kCables> effective_diameter_mm{};
  std::array<double, kCables> length_at_zero_steps_mm{};
  std::optional<double> pulley_radius_mm;  ///< set when the radius was estimated
};

struct GeometryCalibration {
  bool usable = false;
  std::vector<std::string> reasons;  ///< why not usable (gates, rank deficiency); empty when usable
  std::string message;               ///< one-line summary
  std::string mode;                  ///< "camera" or "steps_only"
  RobotConfig robot;                 ///< estimated geometry (the input config with estimates applied)
  DrivesConfig drives;               ///< effective_diameter_mm and length_at_zero_steps_mm estimated
  std::optional<GeometrySigma> sigma;  ///< nullopt when the covariance could not be computed
  std::vector<std::string> undetermined;  ///< what the data cannot determine (and how it was fixed)
  double rms_mm = 0;                 ///< RMS of the kept residuals (cable and camera components)
  double max_residual_mm = 0;        ///< largest kept residual component
  double cable_rms_mm = 0;
  double camera_rms_mm = 0;
  std::vector<int> rejected_rows;    ///< 0-based sample rows left out as outliers
  int samples = 0;                   ///< samples kept
  int total_samples = 0;
  std::string termination;           ///< Ceres termination of the final stage
  int iterations = 0;                ///< all stages
  std::vector<Eigen::Vector2d> poses_mm;  ///< estimated pose of every row (rejected rows too)
};

/// How the problem is solved (benchmarks compare these; the defaults are the production path).
struct GeometrySolveOptions {
  enum class Differentiation { automatic, numeric };
  enum class LinearSolver { schur, dense_qr };
  Differentiation differentiation = Differentiation::automatic;
  /// schur: poses eliminated first (DENSE_SCHUR); dense_qr: one dense system (baseline).
  LinearSolver linear_solver = LinearSolver::schur;
  bool compute_covariance = true;
};

/// Number of geometry unknowns estimated in `mode` ("camera" / "steps_only").
int geometry_parameter_count(const std::string& mode, bool fit_pulley_radius);

/// Names of the geometry parameters in the order of the information matrix of the planner and
/// the rank check: anchors (x, y) x4, length_at_zero x4, effective_diameter x4, [pulley radius].
std::vector<std::string> geometry_parameter_names(bool fit_pulley_radius);

Result<GeometryCalibration> calibrate_geometry(const RobotConfig& robot, const DrivesConfig& drives,
                                               const CalibrationConfig& cal,
                                               const std::vector<CalibrationSample>& samples,
                                               const GeometrySolveOptions& options = {});

}  // namespace cdpr::calib
