#include "geometry_problem.hpp"

#include <cmath>

#include "cdpr/calib/cable_model.hpp"

namespace cdpr::calib::detail {

namespace {

// Cable length from the model minus cable length from the steps, over the cable's sigma.
struct CableCost {
  double steps;
  int direction;
  double steps_per_drum_rev;
  Eigen::Vector2d inlet;
  Eigen::Vector2d offset;
  double inv_sigma;

  template <class T>
  bool operator()(const T* anchor, const T* l0, const T* diameter, const T* radius, const T* pose, T* r) const {
    const T model = cable_length_mm(anchor[0], anchor[1], radius[0], inlet.x(), inlet.y(), pose[0] + offset.x(),
                                    pose[1] + offset.y());
    const T from_steps = cable_length_from_steps_mm(l0[0], diameter[0], steps, direction, steps_per_drum_rev);
    r[0] = (model - from_steps) * inv_sigma;
    return true;
  }
};

// Camera position minus the sample's pose, per axis over the measurement's sigma.
struct CameraCost {
  Eigen::Vector2d measured;
  Eigen::Vector2d inv_sigma;

  template <class T>
  bool operator()(const T* pose, T* r) const {
    r[0] = (pose[0] - measured.x()) * inv_sigma.x();
    r[1] = (pose[1] - measured.y()) * inv_sigma.y();
    return true;
  }
};

ceres::LossFunction* make_loss(Loss loss, double scale) {
  switch (loss) {
    case Loss::huber:
      return new ceres::HuberLoss(scale);
    case Loss::cauchy:
      return new ceres::CauchyLoss(scale);
    case Loss::none:
      break;
  }
  return nullptr;
}

double cable_residual_mm(const GeometryParams& p, const ProblemSetup& s, const CalibrationSample& sample, int row,
                         int i) {
  const auto& a = p.anchor[i];
  const auto& q = p.pose[row];
  const double model = cable_length_mm(a[0], a[1], p.radius, s.inlet[i].x(), s.inlet[i].y(), q[0] + s.offset[i].x(),
                                       q[1] + s.offset[i].y());
  return model - cable_length_from_steps_mm(p.l0[i], p.diameter[i], static_cast<double>(sample.steps[i]),
                                            s.direction[i], s.steps_per_drum_rev);
}

}  // namespace

SampleResiduals sample_residuals(const GeometryParams& p, const ProblemSetup& setup,
                                 const std::vector<CalibrationSample>& samples, int row) {
  SampleResiduals out;
  const CalibrationSample& s = samples[row];
  for (int i = 0; i < kCables; ++i) {
    out.cable_mm[i] = cable_residual_mm(p, setup, s, row, i);
    out.chi = std::max(out.chi, std::abs(out.cable_mm[i]) / setup.cable_sigma_mm);
  }
  if (s.camera_mm && !setup.steps_only) {
    out.has_camera = true;
    out.camera_mm = Eigen::Vector2d(p.pose[row][0], p.pose[row][1]) - *s.camera_mm;
    out.chi = std::max(out.chi, out.camera_mm.cwiseQuotient(setup.camera_sigma_mm[row]).norm());
  }
  return out;
}

void build_problem(BuiltProblem& out, GeometryParams& p, const ProblemSetup& setup,
                   const std::vector<CalibrationSample>& samples, const std::vector<int>& rows, Loss loss,
                   double loss_scale, const GeometrySolveOptions& options) {
  ceres::Problem& problem = out.problem;
  const bool numeric = options.differentiation == GeometrySolveOptions::Differentiation::numeric;
  for (int row : rows) {
    const CalibrationSample& s = samples[row];
    double* pose = p.pose[row].data();
    for (int i = 0; i < kCables; ++i) {
      auto* functor = new CableCost{static_cast<double>(s.steps[i]), setup.direction[i], setup.steps_per_drum_rev,
                                    setup.inlet[i], setup.offset[i], 1.0 / setup.cable_sigma_mm};
      ceres::CostFunction* cost = nullptr;
      if (numeric) {
        cost = new ceres::NumericDiffCostFunction<CableCost, ceres::CENTRAL, 1, 2, 1, 1, 1, 2>(functor);
      } else {
        cost = new ceres::AutoDiffCostFunction<CableCost, 1, 2, 1, 1, 1, 2>(functor);
      }
      problem.AddResidualBlock(cost, make_loss(loss, loss_scale), p.anchor[i].data(), &p.l0[i], &p.diameter[i],
                               &p.radius, pose);
    }
    if (s.camera_mm && !setup.steps_only) {
      auto* functor = new CameraCost{*s.camera_mm, setup.camera_sigma_mm[row].cwiseInverse()};
      ceres::CostFunction* cost = nullptr;
      if (numeric) {
        cost = new ceres::NumericDiffCostFunction<CameraCost, ceres::CENTRAL, 2, 2>(functor);
      } else {
        cost = new ceres::AutoDiffCostFunction<CameraCost, 2, 2>(functor);
      }
      problem.AddResidualBlock(cost, make_loss(loss, loss_scale), pose);
    }
    out.pose_blocks.push_back(pose);
  }
  // Gauge of steps-only mode: anchor 1 at the origin, anchor 2 on the x axis at the configured
  // distance (fixes translation, rotation and scale, which steps alone cannot see).
  if (setup.steps_only) {
    for (int i = 0; i < 2; ++i) {
      problem.SetParameterBlockConstant(p.anchor[i].data());
      out.constant_blocks.push_back(p.anchor[i].data());
    }
  }
  if (!setup.fit_radius) {
    problem.SetParameterBlockConstant(&p.radius);
    out.constant_blocks.push_back(&p.radius);
  }

  // Free geometry blocks in the order of geometry_parameter_names().
  for (int i = 0; i < kCables; ++i) {
    if (setup.steps_only && i < 2) continue;
    out.geometry_blocks.push_back(p.anchor[i].data());
    out.geometry_block_names.push_back({2 * i, 2 * i + 1});
  }
  for (int i = 0; i < kCables; ++i) {
    out.geometry_blocks.push_back(&p.l0[i]);
    out.geometry_block_names.push_back({8 + i});
  }
  for (int i = 0; i < kCables; ++i) {
    out.geometry_blocks.push_back(&p.diameter[i]);
    out.geometry_block_names.push_back({12 + i});
  }
  if (setup.fit_radius) {
    out.geometry_blocks.push_back(&p.radius);
    out.geometry_block_names.push_back({16});
  }
}

ceres::Solver::Summary solve_problem(BuiltProblem& built, const GeometrySolveOptions& options, int max_iterations) {
  ceres::Solver::Options o;
  o.max_num_iterations = max_iterations;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.function_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  if (options.linear_solver == GeometrySolveOptions::LinearSolver::schur) {
    // Poses first: each touches only its own sample, so eliminating them leaves a small dense
    // system in the geometry (the Schur complement), as in bundle adjustment.
    o.linear_solver_type = ceres::DENSE_SCHUR;
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (double* b : built.pose_blocks) ordering->AddElementToGroup(b, 0);
    for (double* b : built.geometry_blocks) ordering->AddElementToGroup(b, 1);
    for (double* b : built.constant_blocks) ordering->AddElementToGroup(b, 1);
    o.linear_solver_ordering = ordering;
  } else {
    o.linear_solver_type = ceres::DENSE_QR;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(o, &built.problem, &summary);
  return summary;
}

}  // namespace cdpr::calib::detail
