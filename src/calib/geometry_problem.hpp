// Private to calib/: the Ceres problem of geometry calibration (parameter storage, residuals,
// one solve stage). Ceres stays out of the public headers.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <Eigen/Core>

#include "cdpr/calib/geometry_calibration.hpp"

namespace cdpr::calib::detail {

/// Everything Ceres estimates; each array is one parameter block.
struct GeometryParams {
  std::array<std::array<double, 2>, kCables> anchor{};
  std::array<double, kCables> l0{};
  std::array<double, kCables> diameter{};
  double radius = 0;
  std::vector<std::array<double, 2>> pose;
};

/// Constants of the problem that are not estimated.
struct ProblemSetup {
  std::array<Eigen::Vector2d, kCables> inlet{};
  std::array<Eigen::Vector2d, kCables> offset{};
  std::array<int, kCables> direction{};
  double steps_per_drum_rev = 1;
  double cable_sigma_mm = 1;
  std::vector<Eigen::Vector2d> camera_sigma_mm;  ///< per sample (used where a camera position exists)
  bool steps_only = false;
  bool fit_radius = false;
  /// cable_model spring: one force-balance residual (2 components) per sample instead of the
  /// four cable-length residuals; `stretch_for_force_mm` = external force / stiffness.
  bool spring = false;
  Eigen::Vector2d stretch_for_force_mm = Eigen::Vector2d::Zero();
};

enum class Loss { none, huber, cauchy };

/// Steps only: the zero lengths that the cable travels (mm, per sample and cable, from the steps
/// with the configured drums) imply for the given anchors, by one linear least-squares solve
/// (travel_start.cpp); nullopt when the samples do not determine them.
std::optional<std::array<double, kCables>> zero_lengths_from_travel(
    const std::array<Eigen::Vector2d, kCables>& anchors, const std::vector<std::array<double, kCables>>& travel_mm);

/// Residuals of one sample, in mm (not normalised), from the current parameter values.
struct SampleResiduals {
  /// rigid: span minus length from the steps; spring: the same signed stretch (negative = slack),
  /// for reports only (the residual is `force_mm`).
  std::array<double, kCables> cable_mm{};
  /// spring: sum of stretch * direction over the taut cables minus force / stiffness, mm.
  Eigen::Vector2d force_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d camera_mm = Eigen::Vector2d::Zero();
  bool has_camera = false;
  /// Largest normalised residual (cable |r|/sigma or the force balance's 2-D norm / sigma, camera
  /// |r|/sigma as a 2-D norm).
  double chi = 0;
};

SampleResiduals sample_residuals(const GeometryParams& p, const ProblemSetup& setup,
                                 const std::vector<CalibrationSample>& samples, int row);

/// A Ceres problem over the rows in `rows`; the blocks point into `p`.
struct BuiltProblem {
  ceres::Problem problem;
  std::vector<double*> geometry_blocks;  ///< free geometry blocks, in geometry_parameter_names order
  std::vector<std::vector<int>> geometry_block_names;  ///< name index of each entry of each block
  std::vector<double*> pose_blocks;
  std::vector<double*> constant_blocks;  ///< gauge and fixed values (still in the ordering)
};

void build_problem(BuiltProblem& out, GeometryParams& p, const ProblemSetup& setup,
                   const std::vector<CalibrationSample>& samples, const std::vector<int>& rows, Loss loss,
                   double loss_scale, const GeometrySolveOptions& options);

ceres::Solver::Summary solve_problem(BuiltProblem& built, const GeometrySolveOptions& options, int max_iterations);

/// Rank check on the column-scaled Jacobian: names the parameters of every near-null direction.
/// Empty when the problem has full rank.
std::vector<std::string> undeterminable_parameters(BuiltProblem& built, bool fit_radius);

}  // namespace cdpr::calib::detail
