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

// Force balance of one sample with one-sided spring cables (the plant of sim/sim_robot.hpp and a
// robot whose commanded lengths are inconsistent): each cable's stretch is its span minus its
// length from the steps; a slack cable (negative stretch) pulls nothing. At equilibrium the
// taut cables' stretches along their directions balance the external force over the stiffness:
// sum_i max(0, s_i) u_i = F / k. In mm of stretch, over the cable sigma.
struct SpringCost {
  std::array<double, kCables> steps;
  std::array<CableState, kCables> state;  ///< taut: no hinge (two-sided); slack: left out
  std::array<int, kCables> direction;
  double steps_per_drum_rev;
  std::array<Eigen::Vector2d, kCables> inlet;
  std::array<Eigen::Vector2d, kCables> offset;
  Eigen::Vector2d stretch_for_force_mm;
  double inv_sigma;

  template <class T>
  bool operator()(const T* a0, const T* a1, const T* a2, const T* a3, const T* l0_0, const T* l0_1, const T* l0_2,
                  const T* l0_3, const T* d0, const T* d1, const T* d2, const T* d3, const T* radius, const T* pose,
                  T* r) const {
    const T* anchor[kCables] = {a0, a1, a2, a3};
    const T* l0[kCables] = {l0_0, l0_1, l0_2, l0_3};
    const T* diameter[kCables] = {d0, d1, d2, d3};
    T fx = T(-stretch_for_force_mm.x());
    T fy = T(-stretch_for_force_mm.y());
    for (std::size_t i = 0; i < kCables; ++i) {
      if (state[i] == CableState::slack) continue;
      const T px = pose[0] + offset[i].x();
      const T py = pose[1] + offset[i].y();
      const T span = cable_length_mm(anchor[i][0], anchor[i][1], radius[0], inlet[i].x(), inlet[i].y(), px, py);
      const T stretch =
          span - cable_length_from_steps_mm(l0[i][0], diameter[i][0], steps[i], direction[i], steps_per_drum_rev);
      // A cable known taut counts with its sign (smooth: a start that calls it slack still has a
      // gradient); otherwise the hinge: slack pulls nothing and says only that it is slack.
      if (state[i] != CableState::taut && stretch <= 0.0) continue;
      T ux, uy;
      cable_direction(anchor[i][0], anchor[i][1], radius[0], inlet[i].x(), inlet[i].y(), px, py, ux, uy);
      fx += stretch * ux;
      fy += stretch * uy;
    }
    r[0] = fx * inv_sigma;
    r[1] = fy * inv_sigma;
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

SpringCost spring_cost(const ProblemSetup& setup, const CalibrationSample& s) {
  SpringCost c;
  for (std::size_t i = 0; i < kCables; ++i) {
    c.steps[i] = static_cast<double>(s.steps[i]);
    c.state[i] = s.cable_state[i];
    c.direction[i] = setup.direction[i];
    c.inlet[i] = setup.inlet[i];
    c.offset[i] = setup.offset[i];
  }
  c.steps_per_drum_rev = setup.steps_per_drum_rev;
  c.stretch_for_force_mm = setup.stretch_for_force_mm;
  c.inv_sigma = 1.0 / setup.cable_sigma_mm;
  return c;
}

}  // namespace

SampleResiduals sample_residuals(const GeometryParams& p, const ProblemSetup& setup,
                                 const std::vector<CalibrationSample>& samples, int row) {
  SampleResiduals out;
  const CalibrationSample& s = samples[row];
  for (int i = 0; i < kCables; ++i) {
    out.cable_mm[i] = cable_residual_mm(p, setup, s, row, i);
    if (!setup.spring && s.cable_state[i] != CableState::slack) out.chi = std::max(out.chi, std::abs(out.cable_mm[i]) / setup.cable_sigma_mm);
  }
  if (setup.spring) {
    SpringCost cost = spring_cost(setup, s);
    cost.inv_sigma = 1.0;
    const double* a[kCables] = {p.anchor[0].data(), p.anchor[1].data(), p.anchor[2].data(), p.anchor[3].data()};
    double r[2];
    cost(a[0], a[1], a[2], a[3], &p.l0[0], &p.l0[1], &p.l0[2], &p.l0[3], &p.diameter[0], &p.diameter[1],
         &p.diameter[2], &p.diameter[3], &p.radius, p.pose[row].data(), r);
    out.force_mm = Eigen::Vector2d(r[0], r[1]);
    out.chi = std::max(out.chi, out.force_mm.norm() / setup.cable_sigma_mm);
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
    if (setup.spring) {
      auto* functor = new SpringCost(spring_cost(setup, s));
      ceres::CostFunction* cost = nullptr;
      if (numeric) {
        cost = new ceres::NumericDiffCostFunction<SpringCost, ceres::CENTRAL, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1,
                                                  2>(functor);
      } else {
        cost = new ceres::AutoDiffCostFunction<SpringCost, 2, 2, 2, 2, 2, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2>(functor);
      }
      problem.AddResidualBlock(cost, make_loss(loss, loss_scale),
                               std::vector<double*>{p.anchor[0].data(), p.anchor[1].data(), p.anchor[2].data(),
                                                    p.anchor[3].data(), &p.l0[0], &p.l0[1], &p.l0[2], &p.l0[3],
                                                    &p.diameter[0], &p.diameter[1], &p.diameter[2], &p.diameter[3],
                                                    &p.radius, pose});
    }
    for (int i = 0; i < kCables && !setup.spring; ++i) {
      if (s.cable_state[i] == CableState::slack) continue;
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
