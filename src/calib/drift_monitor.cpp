// The drift monitor (see the header): a Kalman filter on parameter changes, a CUSUM for jumps,
// a trend for drift.
#include "cdpr/calib/drift_monitor.hpp"

#include "cdpr/calib/drift_self_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/LU>

namespace cdpr::calib {

namespace {

constexpr int kLengths = 0, kDiameters = kDriftFirstDiameter, kAnchors = kDriftFirstAnchor, kCameraX = kDriftFirstCamera,
              kCameraY = kCameraX + 1, kCameraRot = kCameraX + 2;
constexpr int kModelParameters = 16;  ///< lengths, drums, anchors: each a perturbed robot model
// Finite-difference steps: the model error is nearly linear over these.
constexpr double kLengthStepMm = 0.5, kDiameterStepPercent = 0.05, kAnchorStepMm = 0.5;

double step_of(int j) {
  if (j < kDiameters) return kLengthStepMm;
  if (j < kAnchors) return kDiameterStepPercent;
  return kAnchorStepMm;
}

Result<RobotModel> perturbed_model(const RobotModel& m, int j) {
  return with_parameter_change(m, j, Eigen::Vector2d(step_of(j), 0), 1);
}

}  // namespace

const char* to_string(DriftVerdict v) {
  switch (v) {
    case DriftVerdict::fine: return "fine";
    case DriftVerdict::drifting: return "drifting";
    case DriftVerdict::jump: return "jump";
  }
  return "?";
}

std::string DriftMonitor::parameter_name(int j) {
  // snprintf, not string concatenation: GCC 12 raises a false -Werror=restrict on "lit" + string.
  char buf[48];
  if (j < kDiameters) {
    std::snprintf(buf, sizeof buf, "length_at_zero_steps_mm[%d]", j - kLengths);
  } else if (j < kAnchors) {
    std::snprintf(buf, sizeof buf, "effective_diameter_mm[%d]", j - kDiameters);
  } else if (j < kCameraX) {
    std::snprintf(buf, sizeof buf, "anchors_mm[%d].%c", (j - kAnchors) / 2, (j - kAnchors) % 2 == 0 ? 'x' : 'y');
  } else {
    std::snprintf(buf, sizeof buf, "%s", j == kCameraX ? "camera_x_mm" : j == kCameraY ? "camera_y_mm" : "camera_rotation_mrad");
  }
  return buf;
}

namespace {

const char* unit_of(int j) {
  if (j >= kDiameters && j < kAnchors) return "%";
  if (j == kCameraRot) return "mrad";
  return "mm";
}

}  // namespace

Result<DriftMonitor> DriftMonitor::create(const RobotModel& model, const DriftMonitorOptions& options) {
  if (!model.drives().effective_diameter_mm) return fail("drift monitor: the model has no effective drum diameters");
  std::vector<RobotModel> perturbed;
  perturbed.reserve(kModelParameters);
  for (int j = 0; j < kModelParameters; ++j) {
    auto m = perturbed_model(model, j);
    if (!m) return fail("drift monitor: " + parameter_name(j) + ": " + m.error().message);
    perturbed.push_back(std::move(*m));
  }
  return DriftMonitor(model, std::move(perturbed), options);
}

DriftMonitor::DriftMonitor(const RobotModel& model, std::vector<RobotModel> perturbed, const DriftMonitorOptions& o)
    : model_(model), perturbed_(std::move(perturbed)), options_(o), guess_mm_(model.home_mm()) {
  const auto per_s = [](double per_sqrt_h) { return per_sqrt_h * per_sqrt_h / 3600.0; };
  for (int j = 0; j < kDriftParameters; ++j) {
    double prior = o.anchor_prior_mm, walk = per_s(o.anchor_walk_mm_per_sqrt_h);
    if (j < kDiameters) {
      prior = o.length_prior_mm;
      walk = per_s(o.length_walk_mm_per_sqrt_h);
    } else if (j < kAnchors) {
      prior = o.diameter_prior_percent;
      walk = per_s(o.diameter_walk_percent_per_sqrt_h);
    } else if (j == kCameraX || j == kCameraY) {
      prior = o.camera_prior_mm;
      walk = per_s(o.camera_walk_mm_per_sqrt_h);
    } else if (j == kCameraRot) {
      prior = o.camera_rotation_prior_mrad;
      walk = per_s(o.camera_rotation_walk_mrad_per_sqrt_h);
    }
    prior_sigma_[j] = prior;
    walk_per_s_[j] = walk;
  }
  reset();
}

void DriftMonitor::reset() {
  theta_.setZero();
  // Wide open until the reference is taken: whatever static error the model has at the start
  // (a calibration's own error, zero lengths from another power-up) is the reference, not a
  // change; changes are judged from then on.
  p_ = (options_.settle_prior_scale * prior_sigma_).cwiseAbs2().asDiagonal();
  last_t_s_ = -1;
  cusum_ = 0;
  jump_until_s_ = -1;
  jumped_ = false;
  observations_ = 0;
  theta_ref_.setZero();
  ref_t_s_ = -1;
  since_reference_ = 0;
  iso_.fill(Isolation{});
  report_ = DriftReport{};
  report_.message = "fine";
}

DriftMonitor::Sensitivity DriftMonitor::sensitivity(const MotorSteps& steps, Eigen::Vector2d& model_pose_mm) const {
  model_pose_mm = model_.forward(model_.lengths_for_steps(steps), guess_mm_).pose_mm;
  return sensitivity_at(steps, model_pose_mm);
}

DriftMonitor::Sensitivity DriftMonitor::sensitivity_at(const MotorSteps& steps, const Eigen::Vector2d& p0) const {
  Sensitivity a;
  for (int j = 0; j < kModelParameters; ++j) {
    const RobotModel& m = perturbed_[static_cast<std::size_t>(j)];
    const Eigen::Vector2d pj = m.forward(m.lengths_for_steps(steps), p0).pose_mm;
    a.col(j) = (pj - p0) / step_of(j);
  }
  // The camera moved: every measured pose moves with it (x, y), or turns about home.
  const Eigen::Vector2d r = p0 - model_.home_mm();
  a.col(kCameraX) = Eigen::Vector2d(1, 0);
  a.col(kCameraY) = Eigen::Vector2d(0, 1);
  a.col(kCameraRot) = 1e-3 * Eigen::Vector2d(-r.y(), r.x());
  return a;
}

const DriftReport& DriftMonitor::update(const DriftObservation& obs) {
  const ForwardResult f = model_.forward(model_.lengths_for_steps(obs.steps), guess_mm_);
  if (f.residual_max_mm > options_.max_length_residual_mm) {
    ++report_.skipped_inconsistent;
    return report_;
  }
  const Eigen::Vector2d pose = f.pose_mm;
  const Sensitivity a = sensitivity_at(obs.steps, pose);
  if (!obs.measured_mm.allFinite() || !obs.sigma_mm.allFinite() || !pose.allFinite()) return report_;
  guess_mm_ = pose;
  const Eigen::Vector2d e = obs.measured_mm - pose;
  predict(obs.t_s);
  const double nis = correct(a, e, obs.sigma_mm);
  cusum_ = std::max(0.0, cusum_ + std::min(nis, options_.nis_cap) - 2.0 - options_.cusum_allowance);
  ++observations_;
  ++since_reference_;
  if (cusum_ > options_.cusum_threshold) on_jump(obs.t_s);
  if (ref_t_s_ < 0 && since_reference_ >= options_.settle_observations) take_reference(obs.t_s);
  if (nis <= options_.outlier_nis) accumulate(a, e, obs.sigma_mm, obs.t_s);
  build_report(obs.t_s, e.norm());
  return report_;
}

void DriftMonitor::predict(double t_s) {
  if (last_t_s_ >= 0 && t_s > last_t_s_) p_.diagonal() += walk_per_s_ * (t_s - last_t_s_);
  last_t_s_ = std::max(last_t_s_, t_s);
}

double DriftMonitor::correct(const Sensitivity& a, const Eigen::Vector2d& e, const Eigen::Vector2d& sigma) {
  Eigen::Matrix2d r = Eigen::Matrix2d::Zero();
  const double floor2 = options_.model_floor_mm * options_.model_floor_mm;
  r(0, 0) = sigma.x() * sigma.x() + floor2;
  r(1, 1) = sigma.y() * sigma.y() + floor2;
  const Eigen::Matrix<double, kDriftParameters, 2> pa = p_ * a.transpose();
  const Eigen::Matrix2d s = a * pa + r;
  const Eigen::Vector2d nu = e - a * theta_;
  const Eigen::Matrix2d s_inv = s.inverse();
  const double nis = nu.dot(s_inv * nu);
  if (!std::isfinite(nis) || nis > options_.outlier_nis) return std::isfinite(nis) ? nis : options_.nis_cap;
  const Eigen::Matrix<double, kDriftParameters, 2> k = pa * s_inv;
  theta_ += k * nu;
  // Joseph form: stays symmetric and positive over hours of updates.
  const Matrix ika = Matrix::Identity() - k * a;
  p_ = ika * p_ * ika.transpose() + k * r * k.transpose();
  return nis;
}

void DriftMonitor::on_jump(double t_s) {
  jumped_ = true;
  jump_until_s_ = t_s + options_.jump_hold_s;
  cusum_ = 0;
  // Reopen the filter: the parameters may have moved far from where it had settled.
  p_.diagonal() += 25.0 * prior_sigma_.cwiseAbs2();
  // The step is judged against the estimate from before it (taken now if there was none yet):
  // the sums restart here, so they hold only the new state.
  if (ref_t_s_ < 0) theta_ref_ = theta_;
  ref_t_s_ = t_s;
  iso_.fill(Isolation{});
}

void DriftMonitor::take_reference(double t_s) {
  theta_ref_ = theta_;
  ref_t_s_ = t_s;
  iso_.fill(Isolation{});
}

namespace {

struct Group {
  int first;
  int size;
};

Group group_of(int g) {
  if (g < 8) return {g, 1};                          // zero lengths, drums
  if (g < 12) return {kAnchors + 2 * (g - 8), 2};    // anchors (x, y)
  if (g == 12) return {kCameraX, 2};                 // camera (x, y)
  return {kCameraRot, 1};
}

std::string group_name(int g) {
  const Group gr = group_of(g);
  if (gr.size == 1) return DriftMonitor::parameter_name(gr.first);
  if (g == 12) return "camera_mm";
  char buf[32];
  std::snprintf(buf, sizeof buf, "anchors_mm[%d]", g - 8);
  return buf;
}

/// Solves the leading m x m block of n x = b; unused rows are padded with the identity so the
/// fixed-size solve allocates nothing. Returns false when singular.
bool solve_leading(const Eigen::Matrix4d& n, const Eigen::Vector4d& b, int m, Eigen::Vector4d& x, Eigen::Matrix4d& inv) {
  Eigen::Matrix4d padded = Eigen::Matrix4d::Identity();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  for (int i = 0; i < m; ++i) {
    rhs[i] = b[i];
    for (int j = 0; j < m; ++j) padded(i, j) = n(i, j);
  }
  Eigen::FullPivLU<Eigen::Matrix4d> lu(padded);
  if (!lu.isInvertible()) return false;
  inv = lu.inverse();
  x = inv * rhs;
  return x.allFinite();
}

}  // namespace

void DriftMonitor::accumulate(const Sensitivity& a, const Eigen::Vector2d& e, const Eigen::Vector2d& sigma, double t_s) {
  if (ref_t_s_ < 0) return;
  const double floor2 = options_.model_floor_mm * options_.model_floor_mm;
  const Eigen::Vector2d r_inv(1.0 / (sigma.x() * sigma.x() + floor2), 1.0 / (sigma.y() * sigma.y() + floor2));
  const Eigen::Vector2d changed = e - a * theta_ref_;  // the error the reference does not explain
  const double tau_h = (t_s - ref_t_s_) / 3600.0;  // hours: keeps the normal equations well scaled
  for (int g = 0; g < kGroups; ++g) {
    const Group gr = group_of(g);
    Eigen::Matrix<double, 2, 4> cols = Eigen::Matrix<double, 2, 4>::Zero();
    for (int c = 0; c < gr.size; ++c) {
      cols.col(c) = a.col(gr.first + c);
      cols.col(gr.size + c) = tau_h * a.col(gr.first + c);
    }
    Isolation& s = iso_[static_cast<std::size_t>(g)];
    s.n += cols.transpose() * r_inv.asDiagonal() * cols;
    s.b += cols.transpose() * r_inv.asDiagonal() * changed;
  }
}

// If group g alone had changed since the reference, by a step or along a ramp: the best fit, its
// sigma, and how strongly the data say so (the square root of the chi-square it removes).
DriftParameter DriftMonitor::isolate(int g, double t_s, double& ramp_gain) const {
  const Isolation& s = iso_[static_cast<std::size_t>(g)];
  const Group gr = group_of(g);
  DriftParameter d{group_name(g), unit_of(gr.first), gr.size};
  d.first_parameter = gr.first;
  ramp_gain = 0;
  Eigen::Vector4d x;
  Eigen::Matrix4d inv;
  if (!solve_leading(s.n, s.b, gr.size, x, inv)) return d;
  const auto dot = [](const Eigen::Vector4d& u, const Eigen::Vector4d& v, int m) {
    double sum = 0;
    for (int i = 0; i < m; ++i) sum += u[i] * v[i];
    return sum;
  };
  const double step_chi2 = dot(x, s.b, gr.size);
  for (int c = 0; c < gr.size; ++c) {
    d.change[c] = x[c];
    d.sigma[c] = std::sqrt(std::max(0.0, inv(c, c)));
  }
  d.score = std::sqrt(std::max(0.0, step_chi2));
  Eigen::Vector4d xr;
  Eigen::Matrix4d invr;
  if (!solve_leading(s.n, s.b, 2 * gr.size, xr, invr)) return d;
  const double ramp_chi2 = dot(xr, s.b, 2 * gr.size);
  ramp_gain = std::sqrt(std::max(0.0, ramp_chi2 - step_chi2));
  bool ramps = false;
  for (int c = 0; c < gr.size; ++c) {
    d.rate_per_h[c] = xr[gr.size + c];
    d.rate_sigma_per_h[c] = std::sqrt(std::max(0.0, invr(gr.size + c, gr.size + c)));
    ramps = ramps || std::abs(d.rate_per_h[c]) > options_.trend_sigma * d.rate_sigma_per_h[c];
  }
  if (ramps && ramp_gain > options_.trend_sigma) {
    const double tau_h = (t_s - ref_t_s_) / 3600.0;
    for (int c = 0; c < gr.size; ++c) {
      const int r = gr.size + c;
      d.change[c] = xr[c] + xr[r] * tau_h;
      d.sigma[c] = std::sqrt(std::max(0.0, invr(c, c) + 2 * tau_h * invr(c, r) + tau_h * tau_h * invr(r, r)));
    }
    d.score = std::sqrt(std::max(0.0, ramp_chi2));
  } else {
    d.rate_per_h.setZero();
  }
  return d;
}

void DriftMonitor::build_report(double t_s, double model_error_mm) {
  DriftReport& r = report_;
  r.named.clear();
  for (int g = 0; g < kGroups; ++g) {
    double ramp_gain = 0;
    DriftParameter d = isolate(g, t_s, ramp_gain);
    // A group the poses seen so far cannot pin down (all at one pose, say) fits anything: its
    // change is not named however large it comes out.
    const double prior = prior_sigma_[group_of(g).first];
    const bool determined = d.sigma.maxCoeff() <= options_.max_named_sigma_of_prior * prior;
    if (determined && d.score > options_.named_sigma) r.named.push_back(std::move(d));
  }
  std::sort(r.named.begin(), r.named.end(), [](const DriftParameter& a, const DriftParameter& b) { return a.score > b.score; });
  // Judged by the group that explains the change best: a ramp there is drift.
  const bool best_ramps = !r.named.empty() && r.named.front().rate_per_h.squaredNorm() > 0;
  const bool jump = t_s < jump_until_s_ || (jumped_ && !r.named.empty());
  r.verdict = jump ? DriftVerdict::jump : (best_ramps ? DriftVerdict::drifting : DriftVerdict::fine);
  r.cusum = cusum_;
  r.model_error_mm = model_error_mm;
  r.observations = observations_;
  r.message = to_string(r.verdict);
  for (std::size_t i = 0; i < std::min<std::size_t>(r.named.size(), 3); ++i) {
    const DriftParameter& d = r.named[i];
    char buf[200];
    if (d.dimension == 1) {
      std::snprintf(buf, sizeof buf, "%s %s %+.3f %s (%+.3f/h)", i == 0 ? ":" : ",", d.name.c_str(), d.change.x(),
                    d.unit.c_str(), d.rate_per_h.x());
    } else {
      std::snprintf(buf, sizeof buf, "%s %s (%+.3f, %+.3f) %s", i == 0 ? ":" : ",", d.name.c_str(), d.change.x(),
                    d.change.y(), d.unit.c_str());
    }
    r.message += buf;
  }
}

}  // namespace cdpr::calib
