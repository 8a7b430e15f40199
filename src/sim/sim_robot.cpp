#include "cdpr/sim/sim_robot.hpp"

#include <cmath>

#include <Eigen/Dense>

namespace cdpr::sim {

Result<SimRobot> SimRobot::create(const RobotConfig& nominal_robot, const DrivesConfig& nominal_drives,
                                  const SimConfig& sim) {
  auto nominal = RobotModel::create(nominal_robot, nominal_drives);
  if (!nominal) return std::unexpected(nominal.error());
  RobotConfig robot = nominal_robot;
  DrivesConfig drives = nominal_drives;
  const SimTrueGeometry& g = sim.true_geometry;
  for (int i = 0; i < kCables; ++i) robot.anchors_mm[i] += g.anchor_offsets_mm[i];
  const auto& d = g.effective_diameter_mm;
  if (d[0] != 0 || d[1] != 0 || d[2] != 0 || d[3] != 0) drives.effective_diameter_mm = d;
  std::array<double, kCables> l0{};
  for (int i = 0; i < kCables; ++i) l0[i] = nominal->length_at_zero_steps_mm()[i] + g.zero_length_error_mm[i];
  drives.length_at_zero_steps_mm = l0;
  auto truth = RobotModel::create(robot, drives);
  if (!truth) return fail("sim true geometry: " + truth.error().message);
  return SimRobot(std::move(*nominal), std::move(*truth), g.cable_stiffness_N_per_mm, nominal_robot.external_force_N);
}

SimRobotPose SimRobot::pose_for_steps(const MotorSteps& steps, const Eigen::Vector2d& guess_mm) const {
  SimRobotPose out;
  out.paid_out_mm = paid_out_mm(steps);
  const CableLengths& rest = out.paid_out_mm;
  const double k = stiffness_N_per_mm_;
  // Start from the least-squares pose: exact for consistent lengths, close otherwise.
  Eigen::Vector2d p = truth_.forward(rest, guess_mm, 30).pose_mm;
  auto energy = [&](const Eigen::Vector2d& q) {
    double e = -force_N_.dot(q);
    for (int i = 0; i < kCables; ++i) {
      const double s = truth_.cable(i, q).length_mm - rest[i];
      if (s > 0) e += 0.5 * k * s * s;
    }
    return e;
  };
  double e = energy(p);
  Eigen::Vector2d grad = Eigen::Vector2d::Zero();
  for (int it = 0; it < 60; ++it) {
    grad = -force_N_;
    Eigen::Matrix2d h = Eigen::Matrix2d::Identity() * 1e-9 * k;
    for (int i = 0; i < kCables; ++i) {
      const CableGeometry c = truth_.cable(i, p);
      const double s = c.length_mm - rest[i];
      if (s > 0) {
        grad += k * s * c.gradient;
        h += k * c.gradient * c.gradient.transpose();
      }
    }
    if (grad.norm() < 1e-9 * (1.0 + force_N_.norm())) break;
    Eigen::Vector2d step = -h.ldlt().solve(grad);
    if (!step.allFinite()) break;
    // Backtracking: a slack cable turning taut changes the energy's shape.
    double t = 1.0;
    bool improved = false;
    for (int ls = 0; ls < 30; ++ls, t *= 0.5) {
      const Eigen::Vector2d q = p + t * step;
      const double eq = energy(q);
      if (eq < e) {
        p = q;
        e = eq;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  out.pose_mm = p;
  grad = -force_N_;
  for (int i = 0; i < kCables; ++i) {
    const CableGeometry c = truth_.cable(i, p);
    out.span_mm[i] = c.length_mm;
    if (c.length_mm > rest[i]) grad += k * (c.length_mm - rest[i]) * c.gradient;
    const double s = out.span_mm[i] - rest[i];
    out.slack_mm[i] = s < 0 ? -s : 0.0;
    out.stretch_mm[i] = s > 0 ? s : 0.0;
    out.tension_N[i] = s > 0 ? k * s : 0.0;
    if (s > 0) ++out.taut_cables;
  }
  out.supported = out.taut_cables >= 2 && grad.norm() < 1e-3 * (1.0 + force_N_.norm());
  return out;
}

}  // namespace cdpr::sim
