// Rank check of the geometry problem: which parameters the data cannot determine. Works on the
// column-scaled normal matrix with the poses eliminated (Schur complement), so a weakly scaled
// parameter (mm vs. a diameter) is not mistaken for an undetermined one.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include "geometry_problem.hpp"

namespace cdpr::calib::detail {

namespace {
// Singular-value ratio below which a direction counts as undetermined.
constexpr double kMinSingularRatio = 1e-6;
// A parameter is named when its share of a null direction is at least this.
constexpr double kNameShare = 0.15;
}  // namespace

std::vector<std::string> undeterminable_parameters(BuiltProblem& built, bool fit_radius) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = built.geometry_blocks;
  eo.parameter_blocks.insert(eo.parameter_blocks.end(), built.pose_blocks.begin(), built.pose_blocks.end());
  // Ceres aborts (CHECK) on a block it does not know: one whose every residual was removed
  // (rejected rows) is not in the problem any more, so the check cannot run on this build.
  for (double* b : eo.parameter_blocks) {
    if (!built.problem.HasParameterBlock(b)) return {"(a parameter has no residual left; the Jacobian cannot be checked)"};
  }
  eo.apply_loss_function = false;
  ceres::CRSMatrix crs;
  if (!built.problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs)) return {"(the Jacobian could not be evaluated)"};

  Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor>> j(crs.num_rows, crs.num_cols,
                                                                   static_cast<Eigen::Index>(crs.values.size()),
                                                                   crs.rows.data(), crs.cols.data(), crs.values.data());
  const Eigen::MatrixXd a = Eigen::MatrixXd(Eigen::SparseMatrix<double>(j.transpose() * j));

  const std::vector<std::string> all_names = geometry_parameter_names(fit_radius);
  std::vector<std::string> names;  // one per geometry column
  for (const auto& block : built.geometry_block_names) {
    for (int n : block) names.push_back(all_names[n]);
  }
  const Eigen::Index g = static_cast<Eigen::Index>(names.size());
  const Eigen::Index np = static_cast<Eigen::Index>(built.pose_blocks.size());

  std::vector<std::string> out;
  auto add = [&](const std::string& s) {
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  };
  Eigen::VectorXd scale = a.diagonal().cwiseSqrt();
  for (Eigen::Index k = 0; k < a.cols(); ++k) {
    if (scale[k] > 0) continue;
    add(k < g ? names[k] : fmt::format("the pose of sample {}", (k - g) / 2));
    scale[k] = 1;  // keep the scaled matrix finite; the column is reported already
  }
  const Eigen::MatrixXd as = scale.cwiseInverse().asDiagonal() * a * scale.cwiseInverse().asDiagonal();

  Eigen::MatrixXd schur = as.topLeftCorner(g, g);
  for (Eigen::Index s = 0; s < np; ++s) {
    const Eigen::Index c = g + 2 * s;
    const Eigen::Matrix2d pp = as.block<2, 2>(c, c);
    Eigen::JacobiSVD<Eigen::Matrix2d> svd(pp);
    if (svd.singularValues()[1] < kMinSingularRatio * kMinSingularRatio * svd.singularValues()[0] ||
        svd.singularValues()[0] <= 0) {
      add(fmt::format("the pose of sample {}", s));
      continue;
    }
    const Eigen::MatrixXd gp = as.block(0, c, g, 2);
    schur.noalias() -= gp * pp.inverse() * gp.transpose();
  }
  if (g == 0) return out;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(schur);
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  const double top = std::max(lambda[g - 1], 1e-300);
  for (Eigen::Index k = 0; k < g; ++k) {
    if (lambda[k] >= kMinSingularRatio * kMinSingularRatio * top) break;
    const Eigen::VectorXd v = eig.eigenvectors().col(k).normalized();
    for (Eigen::Index n = 0; n < g; ++n) {
      if (v[n] * v[n] >= kNameShare) add(names[n]);
    }
  }
  return out;
}

}  // namespace cdpr::calib::detail
