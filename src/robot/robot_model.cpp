#include "cdpr/robot/robot_model.hpp"

#include <cmath>

#include <Eigen/Cholesky>

#include "cdpr/core/units.hpp"

namespace cdpr {

double steps_per_mm(const DrivesConfig& d, double effective_diameter_mm) {
  return static_cast<double>(d.full_steps_per_rev) * d.microsteps * d.gear_ratio / (kPi * effective_diameter_mm);
}

Result<RobotModel> RobotModel::create(const RobotConfig& robot, const DrivesConfig& drives) {
  if (!robot.home_mm || !drives.effective_diameter_mm) {
    return fail("robot model: config not finalized (home or effective diameters missing)");
  }
  RobotModel m;
  m.robot_ = robot;
  m.drives_ = drives;
  for (int i = 0; i < kCables; ++i) {
    const double a = deg_to_rad(robot.pulley_inlet_deg[i]);
    m.inlet_[i] = Eigen::Vector2d(std::cos(a), std::sin(a));
    m.steps_per_mm_[i] = cdpr::steps_per_mm(drives, (*drives.effective_diameter_mm)[i]);
  }
  for (int i = 0; i < kCables; ++i) {
    if (!m.cable(i, *robot.home_mm).valid) {
      return fail("robot model: home pose is on or inside pulley " + std::to_string(i + 1));
    }
  }
  if (drives.length_at_zero_steps_mm) {
    for (int i = 0; i < kCables; ++i) m.length_at_zero_mm_[i] = (*drives.length_at_zero_steps_mm)[i];
  } else {
    m.length_at_zero_mm_ = m.lengths_mm(*robot.home_mm);
  }
  return m;
}

CableGeometry RobotModel::cable(int i, const Eigen::Vector2d& pose_mm) const {
  return cable_geometry(robot_.anchors_mm[i], robot_.pulley_radius_mm, inlet_[i],
                        pose_mm + robot_.platform_offsets_mm[i]);
}

CableLengths RobotModel::lengths_mm(const Eigen::Vector2d& pose_mm) const {
  CableLengths l;
  for (int i = 0; i < kCables; ++i) l[i] = cable(i, pose_mm).length_mm;
  return l;
}

Jacobian RobotModel::jacobian(const Eigen::Vector2d& pose_mm) const {
  Jacobian j;
  for (int i = 0; i < kCables; ++i) j.row(i) = cable(i, pose_mm).gradient.transpose();
  return j;
}

ForwardResult RobotModel::forward(const CableLengths& given, const Eigen::Vector2d& guess, int max_iterations) const {
  ForwardResult out;
  out.pose_mm = guess;
  if (!given.allFinite() || !guess.allFinite()) return out;

  auto residual = [&](const Eigen::Vector2d& p) { return CableLengths(lengths_mm(p) - given); };
  Eigen::Vector2d p = guess;
  CableLengths r = residual(p);
  double cost = r.squaredNorm();
  double lambda = 1e-6;
  for (int it = 0; it < max_iterations; ++it) {
    out.iterations = it + 1;
    const Jacobian j = jacobian(p);
    const Eigen::Matrix2d jtj = j.transpose() * j;
    const Eigen::Vector2d g = j.transpose() * r;
    bool improved = false;
    Eigen::Vector2d step = Eigen::Vector2d::Zero();
    // Raise the damping until the step lowers the cost (bounded: lambda grows by 10 each try).
    for (int tries = 0; tries < 12 && !improved; ++tries) {
      Eigen::Matrix2d a = jtj;
      a.diagonal() *= (1.0 + lambda);
      step = -a.ldlt().solve(g);
      if (!step.allFinite()) break;
      const Eigen::Vector2d trial = p + step;
      const CableLengths rt = residual(trial);
      const double ct = rt.squaredNorm();
      if (ct <= cost) {
        p = trial;
        r = rt;
        cost = ct;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved || step.norm() < 1e-12 * (1.0 + p.norm())) break;
  }
  // Converged means the normal equations are satisfied (gradient ~ 0), whatever the residual.
  const Jacobian j = jacobian(p);
  const double grad = (j.transpose() * r).norm();
  out.converged = p.allFinite() && grad < 1e-6 * (1.0 + std::sqrt(cost));
  out.pose_mm = p;
  out.residual_mm = r;
  out.residual_rms_mm = std::sqrt(cost / kCables);
  out.residual_max_mm = r.cwiseAbs().maxCoeff();
  return out;
}

MotorSteps RobotModel::steps_for_lengths(const CableLengths& lengths) const {
  MotorSteps s{};
  for (int i = 0; i < kCables; ++i) {
    const double v = drives_.direction[i] * (lengths[i] - length_at_zero_mm_[i]) * steps_per_mm_[i];
    s[i] = std::llround(v);
  }
  return s;
}

std::array<double, kCables> RobotModel::axis_mm_for_steps(const MotorSteps& steps) const {
  std::array<double, kCables> a{};
  for (int i = 0; i < kCables; ++i) a[i] = static_cast<double>(steps[i]) / steps_per_mm_[i];
  return a;
}

MotorSteps RobotModel::steps_for_axis_mm(const std::array<double, kCables>& axis_mm) const {
  MotorSteps s{};
  for (int i = 0; i < kCables; ++i) s[i] = std::llround(axis_mm[i] * steps_per_mm_[i]);
  return s;
}

CableLengths RobotModel::lengths_for_steps(const MotorSteps& steps) const {
  CableLengths l;
  for (int i = 0; i < kCables; ++i) {
    l[i] = length_at_zero_mm_[i] + drives_.direction[i] * static_cast<double>(steps[i]) / steps_per_mm_[i];
  }
  return l;
}

}  // namespace cdpr
