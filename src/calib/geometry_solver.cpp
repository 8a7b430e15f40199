// The stages of a geometry calibration: initial values, a convex robust solve (Huber), a
// redescending one (Cauchy) that lets outliers go, rejection by row, a plain least-squares
// solve on the kept rows (so the covariance means what it says), then the quality gates.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numeric>

#include "cdpr/calib/cable_model.hpp"
#include "cdpr/core/units.hpp"
#include "geometry_problem.hpp"

namespace cdpr::calib {

using detail::GeometryParams;
using detail::ProblemSetup;

int geometry_parameter_count(const std::string& mode, bool fit_pulley_radius) {
  const int n = 2 * kCables + kCables + kCables + (fit_pulley_radius ? 1 : 0);  // 8 anchor + 4 L0 + 4 D (+ r)
  return mode == "steps_only" ? n - 4 : n;
}

std::vector<std::string> geometry_parameter_names(bool fit_pulley_radius) {
  std::vector<std::string> n;
  for (int i = 0; i < kCables; ++i) {
    n.push_back(fmt::format("robot.anchors_mm[{}].x", i));
    n.push_back(fmt::format("robot.anchors_mm[{}].y", i));
  }
  for (int i = 0; i < kCables; ++i) n.push_back(fmt::format("drives.length_at_zero_steps_mm[{}]", i));
  for (int i = 0; i < kCables; ++i) n.push_back(fmt::format("drives.effective_diameter_mm[{}]", i));
  if (fit_pulley_radius) n.push_back("robot.pulley_radius_mm");
  return n;
}

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string termination_name(const ceres::Solver::Summary& s) {
  return ceres::TerminationTypeToString(s.termination_type);
}

// Expresses the configured geometry in the steps-only gauge: anchor 1 at the origin, anchor 2 on
// the +x axis (a rigid motion, so distances and the configured scale are kept).
void to_gauge_frame(RobotConfig& r) {
  const Eigen::Vector2d a0 = r.anchors_mm[0];
  const Eigen::Vector2d d = r.anchors_mm[1] - a0;
  const double angle = std::atan2(d.y(), d.x());
  const Eigen::Rotation2Dd rot(-angle);
  for (auto& a : r.anchors_mm) a = rot * (a - a0);
  r.anchors_mm[1].y() = 0;
  for (auto& o : r.platform_offsets_mm) o = rot * o;
  for (auto& deg : r.pulley_inlet_deg) deg -= rad_to_deg(angle);
  if (r.home_mm) r.home_mm = rot * (*r.home_mm - a0);
}

Result<void> check_input(const std::vector<CalibrationSample>& samples, const DrivesConfig& drives,
                         const std::string& mode, bool fit_radius) {
  const int n = static_cast<int>(samples.size());
  const int params = geometry_parameter_count(mode, fit_radius);
  if (n < params) {
    return fail(fmt::format("{} samples for {} geometry parameters ({} mode): need at least {} samples", n, params,
                            mode, params));
  }
  for (int r = 0; r < n; ++r) {
    if (samples[r].camera_mm && !samples[r].camera_mm->allFinite()) {
      return fail(fmt::format("row {}, column {}: not a finite number", r,
                              std::isfinite(samples[r].camera_mm->x()) ? "y_mm" : "x_mm"));
    }
    if (samples[r].camera_sigma_mm &&
        (!samples[r].camera_sigma_mm->allFinite() || (samples[r].camera_sigma_mm->array() <= 0).any())) {
      return fail(fmt::format("row {}, column sigma_x_mm/sigma_y_mm: sigma must be a positive finite number", r));
    }
  }
  // All samples at one pose: every cable moved less than 1 mm over the whole data set.
  const double d = (*drives.effective_diameter_mm)[0];
  const double mm_per_step = 1.0 / steps_per_mm(drives, d);
  double travel_mm = 0;
  for (int i = 0; i < kCables; ++i) {
    auto [lo, hi] = std::minmax_element(samples.begin(), samples.end(),
                                        [i](const auto& a, const auto& b) { return a.steps[i] < b.steps[i]; });
    travel_mm = std::max(travel_mm, static_cast<double>(hi->steps[i] - lo->steps[i]) * mm_per_step);
  }
  if (travel_mm < 1.0) {
    return fail(fmt::format("all {} samples are at one pose (no cable moved more than {:.3f} mm): "
                            "record samples spread over the workspace",
                            n, travel_mm));
  }
  return {};
}

struct Stats {
  double rms_mm = 0, max_mm = 0, cable_rms_mm = 0, camera_rms_mm = 0, chi2 = 0;
  int residuals = 0;
};

Stats residual_stats(const GeometryParams& p, const ProblemSetup& setup, const std::vector<CalibrationSample>& samples,
                     const std::vector<int>& rows) {
  Stats s;
  double sum = 0, cable_sum = 0, cam_sum = 0;
  int cable_n = 0, cam_n = 0;
  for (int row : rows) {
    const detail::SampleResiduals r = detail::sample_residuals(p, setup, samples, row);
    // The cable part: the four length residuals (rigid) or the force balance's two (spring).
    const Eigen::Vector4d cable = setup.spring ? Eigen::Vector4d(r.force_mm.x(), r.force_mm.y(), 0, 0)
                                               : Eigen::Vector4d(r.cable_mm[0], r.cable_mm[1], r.cable_mm[2], r.cable_mm[3]);
    for (int k = 0; k < (setup.spring ? 2 : kCables); ++k) {
      if (!setup.spring && samples[row].cable_state[k] == CableState::slack) continue;
      const double c = cable[k];
      cable_sum += c * c;
      s.chi2 += c * c / (setup.cable_sigma_mm * setup.cable_sigma_mm);
      s.max_mm = std::max(s.max_mm, std::abs(c));
      ++cable_n;
    }
    if (r.has_camera) {
      for (int k = 0; k < 2; ++k) {
        const double c = r.camera_mm[k];
        cam_sum += c * c;
        s.chi2 += c * c / (setup.camera_sigma_mm[row][k] * setup.camera_sigma_mm[row][k]);
        s.max_mm = std::max(s.max_mm, std::abs(c));
        ++cam_n;
      }
    }
  }
  sum = cable_sum + cam_sum;
  s.residuals = cable_n + cam_n;
  s.rms_mm = s.residuals ? std::sqrt(sum / s.residuals) : 0;
  s.cable_rms_mm = cable_n ? std::sqrt(cable_sum / cable_n) : 0;
  s.camera_rms_mm = cam_n ? std::sqrt(cam_sum / cam_n) : 0;
  return s;
}

// Initial values: the configured geometry; zero lengths from the camera (median, robust to
// outliers) when there is one, else the configured ones; poses by forward kinematics.
Result<GeometryParams> initial_values(const RobotConfig& robot, const DrivesConfig& drives,
                                      const std::vector<CalibrationSample>& samples, bool steps_only) {
  auto model0 = RobotModel::create(robot, drives);
  if (!model0) return std::unexpected(model0.error());
  GeometryParams p;
  for (int i = 0; i < kCables; ++i) {
    p.anchor[i] = {robot.anchors_mm[i].x(), robot.anchors_mm[i].y()};
    p.diameter[i] = (*drives.effective_diameter_mm)[i];
    p.l0[i] = model0->length_at_zero_steps_mm()[i];
  }
  p.radius = robot.pulley_radius_mm;
  if (!steps_only) {
    for (int i = 0; i < kCables; ++i) {
      std::vector<double> l0;
      for (const auto& s : samples) {
        if (!s.camera_mm || s.cable_state[i] == CableState::slack) continue;
        const double travel = drives.direction[i] * static_cast<double>(s.steps[i]) / model0->steps_per_mm(i);
        l0.push_back(model0->cable(i, *s.camera_mm).length_mm - travel);
      }
      if (!l0.empty()) p.l0[i] = median(std::move(l0));
    }
  } else {
    // No camera: the travels alone give the zero lengths (the configured ones may be far off).
    std::vector<std::array<double, kCables>> travel;
    for (const auto& s : samples) {
      std::array<double, kCables> t{};
      for (int i = 0; i < kCables; ++i) t[i] = drives.direction[i] * static_cast<double>(s.steps[i]) / model0->steps_per_mm(i);
      travel.push_back(t);
    }
    if (const auto l0 = detail::zero_lengths_from_travel(robot.anchors_mm, travel)) p.l0 = *l0;
  }
  DrivesConfig d = drives;
  d.length_at_zero_steps_mm = p.l0;
  auto model = RobotModel::create(robot, d);
  if (!model) return std::unexpected(model.error());
  for (const auto& s : samples) {
    // Where the camera saw it, when it did: forward kinematics of inconsistent lengths (slack,
    // stretch) can be millimetres off, and a one-sided cable model has no gradient to recover.
    const ForwardResult f = model->forward(model->lengths_for_steps(s.steps));
    const Eigen::Vector2d q = s.camera_mm && !steps_only ? *s.camera_mm
                              : f.pose_mm.allFinite()    ? f.pose_mm
                                                         : model->home_mm();
    p.pose.push_back({q.x(), q.y()});
  }
  return p;
}

std::vector<std::string> quality_gates(const GeometryCalibration& c, const CalibrationConfig& cal,
                                       const RobotConfig& robot, const std::vector<Eigen::Vector2d>& kept_poses) {
  std::vector<std::string> reasons;
  if (c.samples < cal.min_samples) {
    reasons.push_back(fmt::format("only {} samples kept, calibration.min_samples is {}", c.samples, cal.min_samples));
  }
  const double rejected = static_cast<double>(c.rejected_rows.size()) / std::max(1, c.total_samples);
  if (rejected > cal.max_rejected_fraction) {
    reasons.push_back(fmt::format("{} of {} samples rejected as outliers (more than calibration.max_rejected_fraction "
                                  "{})",
                                  c.rejected_rows.size(), c.total_samples, cal.max_rejected_fraction));
  }
  Eigen::Vector2d lo = robot.anchors_mm[0], hi = robot.anchors_mm[0];
  for (const auto& a : robot.anchors_mm) {
    lo = lo.cwiseMin(a);
    hi = hi.cwiseMax(a);
  }
  const Eigen::Vector2d work = ((hi - lo).array() - 2.0 * robot.workspace_margin_mm).cwiseMax(1.0).matrix();
  Eigen::Vector2d plo = kept_poses.empty() ? Eigen::Vector2d::Zero() : kept_poses[0];
  Eigen::Vector2d phi = plo;
  for (const auto& q : kept_poses) {
    plo = plo.cwiseMin(q);
    phi = phi.cwiseMax(q);
  }
  const Eigen::Vector2d spread = (phi - plo).cwiseQuotient(work);
  for (int k = 0; k < 2; ++k) {
    if (spread[k] < cal.min_spread_fraction) {
      reasons.push_back(fmt::format("the samples span {:.0f} % of the workspace in {}, calibration.min_spread_fraction "
                                    "is {:.0f} %",
                                    100 * spread[k], k == 0 ? "x" : "y", 100 * cal.min_spread_fraction));
    }
  }
  if (c.rms_mm > cal.max_rms_mm) {
    reasons.push_back(fmt::format("residual RMS {:.4f} mm exceeds calibration.max_rms_mm {}", c.rms_mm, cal.max_rms_mm));
  }
  if (c.max_residual_mm > cal.max_residual_mm) {
    reasons.push_back(fmt::format("largest residual {:.4f} mm exceeds calibration.max_residual_mm {}",
                                  c.max_residual_mm, cal.max_residual_mm));
  }
  return reasons;
}

// The solve mode (`auto` resolved) once the config and the samples are known to fit it.
Result<std::string> solve_mode(const RobotConfig& robot, const DrivesConfig& drives, const CalibrationConfig& cal,
                               const std::vector<CalibrationSample>& samples) {
  if (!robot.home_mm || !drives.effective_diameter_mm) return fail("geometry calibration: config not finalized");
  const bool any_camera = std::any_of(samples.begin(), samples.end(), [](const auto& s) { return s.camera_mm; });
  std::string mode = cal.mode;
  if (mode == "auto") mode = any_camera ? "camera" : "steps_only";
  if (mode == "camera" && !any_camera) {
    return fail("calibration.mode is camera but no sample has x_mm, y_mm (use steps_only)");
  }
  if (cal.cable_model == "spring" && mode == "steps_only") {
    return fail("calibration.cable_model spring needs the camera (steps only: use cable_model rigid)");
  }
  if (cal.fit_pulley_radius && robot.pulley_radius_mm <= 0) {
    return fail("calibration.fit_pulley_radius needs the pulley model (robot.pulley_radius_mm > 0)");
  }
  if (auto ok = check_input(samples, drives, mode, cal.fit_pulley_radius); !ok) return std::unexpected(ok.error());
  return mode;
}

ProblemSetup problem_setup(const RobotConfig& robot, const DrivesConfig& drives, const CalibrationConfig& cal,
                           const std::vector<CalibrationSample>& samples, bool steps_only, bool spring) {
  ProblemSetup setup;
  for (int i = 0; i < kCables; ++i) {
    const double a = deg_to_rad(robot.pulley_inlet_deg[i]);
    setup.inlet[i] = Eigen::Vector2d(std::cos(a), std::sin(a));
    setup.offset[i] = robot.platform_offsets_mm[i];
    setup.direction[i] = drives.direction[i];
  }
  setup.steps_per_drum_rev = static_cast<double>(drives.full_steps_per_rev) * drives.microsteps * drives.gear_ratio;
  setup.cable_sigma_mm = cal.cable_sigma_mm;
  for (const auto& s : samples) {
    setup.camera_sigma_mm.push_back(s.camera_sigma_mm.value_or(Eigen::Vector2d::Constant(cal.camera_sigma_mm)));
  }
  setup.steps_only = steps_only;
  setup.spring = spring;
  setup.stretch_for_force_mm = robot.external_force_N / cal.cable_stiffness_N_per_mm;
  setup.fit_radius = cal.fit_pulley_radius;
  return setup;
}

/// The last plain solve on the rows kept after rejection (no problem: too few rows were left).
struct FinalSolve {
  std::vector<int> kept;
  ceres::Solver::Summary summary;
  std::unique_ptr<detail::BuiltProblem> problem;
};

/// Every stage of the solve on `p`; counts iterations and lists rejected rows in `out`.
FinalSolve solve_stages(GeometryParams& p, const ProblemSetup& setup, const std::vector<CalibrationSample>& samples,
                        const CalibrationConfig& cal, const std::string& mode, const GeometrySolveOptions& options,
                        GeometryCalibration& out) {
  std::vector<int> rows(samples.size());
  std::iota(rows.begin(), rows.end(), 0);
  if (setup.spring) {
    // Rows whose every cable state is known (the robot hanging on its upper cables, the others
    // paid out) make a smooth problem without hinges: solve them first, so the hinge of the other
    // rows starts from cables that are right (a hinge that calls a taut cable slack has no
    // gradient to bring it back).
    std::vector<int> known;
    for (int row : rows) {
      const auto& st = samples[row].cable_state;
      if (std::none_of(st.begin(), st.end(), [](CableState c) { return c == CableState::unknown; })) known.push_back(row);
    }
    if (!known.empty() && known.size() < rows.size()) {
      detail::BuiltProblem built;
      detail::build_problem(built, p, setup, samples, known, detail::Loss::none, 1.0, options);
      const auto summary = detail::solve_problem(built, options, cal.max_iterations);
      out.iterations += static_cast<int>(summary.iterations.size());
    }
  }
  // Stages 1 and 2 on every row: Huber first (convex, safe from far initial values), then Cauchy.
  for (detail::Loss loss : {detail::Loss::huber, detail::Loss::cauchy}) {
    detail::BuiltProblem built;
    detail::build_problem(built, p, setup, samples, rows, loss, cal.robust_loss_scale, options);
    const auto summary = detail::solve_problem(built, options, cal.max_iterations);
    out.iterations += static_cast<int>(summary.iterations.size());
  }
  // Reject, solve plainly on the kept rows, and re-check (an outlier can hide behind another).
  FinalSolve f;
  for (int round = 0; round < 3; ++round) {
    std::vector<int> next;
    out.rejected_rows.clear();
    for (int row : rows) {
      const detail::SampleResiduals r = detail::sample_residuals(p, setup, samples, row);
      (r.chi > cal.outlier_threshold_sigma ? out.rejected_rows : next).push_back(row);
    }
    if (round > 0 && next == f.kept) break;
    f.kept = std::move(next);
    if (static_cast<int>(f.kept.size()) < geometry_parameter_count(mode, cal.fit_pulley_radius)) break;
    f.problem = std::make_unique<detail::BuiltProblem>();
    detail::build_problem(*f.problem, p, setup, samples, f.kept, detail::Loss::none, 1.0, options);
    f.summary = detail::solve_problem(*f.problem, options, cal.max_iterations);
    out.iterations += static_cast<int>(f.summary.iterations.size());
  }
  return f;
}

/// The estimates in config form (robot, drives, poses), and what steps alone cannot determine.
void store_estimates(GeometryCalibration& out, const GeometryParams& p, const RobotConfig& robot,
                     const DrivesConfig& drives, bool steps_only) {
  out.robot = robot;
  out.drives = drives;
  std::array<double, kCables> diam{}, l0{};
  for (int i = 0; i < kCables; ++i) {
    out.robot.anchors_mm[i] = Eigen::Vector2d(p.anchor[i][0], p.anchor[i][1]);
    diam[i] = p.diameter[i];
    l0[i] = p.l0[i];
  }
  out.drives.effective_diameter_mm = diam;
  out.drives.length_at_zero_steps_mm = l0;
  out.robot.pulley_radius_mm = p.radius;
  for (const auto& q : p.pose) out.poses_mm.emplace_back(q[0], q[1]);
  if (steps_only) {
    out.undetermined = {
        "robot.anchors_mm[0]: fixed at the origin (steps alone cannot see where the robot is)",
        "robot.anchors_mm[1].y: fixed at 0 (steps alone cannot see how the robot is turned)",
        fmt::format("scale: robot.anchors_mm[1].x fixed at the configured anchor spacing {} mm (steps alone cannot "
                    "see the robot's size); effective diameters and zero lengths are relative to it",
                    robot.anchors_mm[1].x())};
  }
}

/// out.sigma from the final problem's covariance; a reason when it cannot be had.
void estimate_sigma(GeometryCalibration& out, const GeometryParams& p, detail::BuiltProblem& problem, const Stats& st,
                    const std::string& mode, const CalibrationConfig& cal, bool steps_only,
                    std::vector<std::string>& reasons) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.num_threads = 1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (double* b : problem.geometry_blocks) blocks.emplace_back(b, b);
  if (!cov.Compute(blocks, &problem.problem)) {
    reasons.push_back("the covariance could not be computed (rank deficient problem)");
    return;
  }
  // A-priori sigmas, inflated when the fit is worse than they claim (never deflated).
  const int unknowns = geometry_parameter_count(mode, cal.fit_pulley_radius) + 2 * out.samples;
  const int dof = std::max(1, st.residuals - unknowns);
  const double inflate = std::sqrt(std::max(1.0, st.chi2 / dof));
  GeometrySigma sg;
  bool finite = true;
  auto sigma_of = [&](const double* b, int size, int k) {
    double c[4] = {0, 0, 0, 0};
    cov.GetCovarianceBlock(b, b, c);
    const double v = std::sqrt(std::max(0.0, c[k * size + k])) * inflate;
    finite = finite && std::isfinite(v);
    return v;
  };
  for (int i = 0; i < kCables; ++i) {
    if (!(steps_only && i < 2)) {
      sg.anchors_mm[i] = Eigen::Vector2d(sigma_of(p.anchor[i].data(), 2, 0), sigma_of(p.anchor[i].data(), 2, 1));
    }
    sg.length_at_zero_steps_mm[i] = sigma_of(&p.l0[i], 1, 0);
    sg.effective_diameter_mm[i] = sigma_of(&p.diameter[i], 1, 0);
  }
  if (cal.fit_pulley_radius) sg.pulley_radius_mm = sigma_of(&p.radius, 1, 0);
  if (finite) {
    out.sigma = sg;
  } else {
    reasons.push_back("the covariance is not finite (rank deficient problem)");
  }
}

}  // namespace

Result<GeometryCalibration> calibrate_geometry(const RobotConfig& robot_in, const DrivesConfig& drives_in,
                                               const CalibrationConfig& cal,
                                               const std::vector<CalibrationSample>& samples,
                                               const GeometrySolveOptions& options) {
  if (samples.empty()) return fail("no samples");
  auto resolved = solve_mode(robot_in, drives_in, cal, samples);
  if (!resolved) return std::unexpected(resolved.error());
  const std::string mode = std::move(*resolved);
  const bool steps_only = mode == "steps_only";
  const bool spring = cal.cable_model == "spring";

  RobotConfig robot = robot_in;
  if (steps_only) to_gauge_frame(robot);
  auto init = initial_values(robot, drives_in, samples, steps_only);
  if (!init) return std::unexpected(init.error());
  GeometryParams p = std::move(*init);
  const ProblemSetup setup = problem_setup(robot, drives_in, cal, samples, steps_only, spring);

  GeometryCalibration out;
  out.mode = mode;
  out.total_samples = static_cast<int>(samples.size());
  FinalSolve final_solve = solve_stages(p, setup, samples, cal, mode, options, out);
  const std::vector<int>& kept = final_solve.kept;
  out.samples = static_cast<int>(kept.size());
  store_estimates(out, p, robot, drives_in, steps_only);

  const Stats st = residual_stats(p, setup, samples, kept);
  out.rms_mm = st.rms_mm;
  out.max_residual_mm = st.max_mm;
  out.cable_rms_mm = st.cable_rms_mm;
  out.camera_rms_mm = st.camera_rms_mm;
  out.termination = final_solve.problem ? termination_name(final_solve.summary) : "NOT_SOLVED";

  std::vector<std::string> reasons;
  const ceres::Solver::Summary& final_summary = final_solve.summary;
  if (!final_solve.problem) {
    reasons.push_back(fmt::format("only {} samples left after rejecting outliers, too few to solve", kept.size()));
  } else if (final_summary.termination_type == ceres::FAILURE || final_summary.termination_type == ceres::NO_CONVERGENCE) {
    reasons.push_back("the solver did not converge: " + final_summary.message);
  }
  if (final_solve.problem) {
    const std::vector<std::string> missing = detail::undeterminable_parameters(*final_solve.problem, cal.fit_pulley_radius);
    if (!missing.empty()) {
      std::string list;
      for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
      reasons.push_back("rank deficient: the data cannot determine " + list);
      out.undetermined.insert(out.undetermined.end(), missing.begin(), missing.end());
    } else if (options.compute_covariance) {
      estimate_sigma(out, p, *final_solve.problem, st, mode, cal, steps_only, reasons);
    }
    std::vector<Eigen::Vector2d> kept_poses;
    for (int row : kept) kept_poses.push_back(out.poses_mm[row]);
    const auto gates = quality_gates(out, cal, out.robot, kept_poses);
    reasons.insert(reasons.end(), gates.begin(), gates.end());
  }
  out.reasons = reasons;
  out.usable = reasons.empty();
  out.message = out.usable
                    ? fmt::format("{} calibration usable: {} of {} samples kept, RMS {:.4f} mm, largest {:.4f} mm",
                                  mode, out.samples, out.total_samples, out.rms_mm, out.max_residual_mm)
                    : fmt::format("{} calibration not usable: {}", mode, reasons.front());
  return out;
}

}  // namespace cdpr::calib
