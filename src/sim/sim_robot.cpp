#include "cdpr/sim/sim_robot.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace cdpr::sim {

namespace {

// One sudden fault applied to a robot's configs (their zero lengths given explicitly).
void apply_fault(const SimFault& f, RobotConfig& robot, DrivesConfig& drives) {
  const auto i = static_cast<std::size_t>(f.index);
  switch (f.kind) {
    case SimFault::Kind::slip: (*drives.length_at_zero_steps_mm)[i] += f.amount.x(); break;
    // The whole cable paid out since steps 0 as if on the new layer: the pose moves at once by
    // that fraction of it (a jump the drift monitor sees as the drum's diameter).
    case SimFault::Kind::drum: (*drives.effective_diameter_mm)[i] *= 1.0 + f.amount.x() / 100.0; break;
    case SimFault::Kind::anchor: robot.anchors_mm[i] += f.amount; break;
    case SimFault::Kind::creep:
    case SimFault::Kind::camera: break;  // creep: over time (SimRobot::truth_at); camera: the renderer's
  }
}

}  // namespace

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
  std::vector<Phase> phases;
  phases.push_back({kBeforeFaults_s, std::move(*truth)});
  std::vector<SimFault> sudden, creeps;
  for (const SimFault& f : sim.faults) {
    if (f.kind == SimFault::Kind::camera) continue;  // the robot is where it was
    (f.kind == SimFault::Kind::creep ? creeps : sudden).push_back(f);
  }
  std::stable_sort(sudden.begin(), sudden.end(), [](const SimFault& a, const SimFault& b) { return a.at_s < b.at_s; });
  for (const SimFault& f : sudden) {
    if (!drives.effective_diameter_mm) drives.effective_diameter_mm = phases.back().truth.drives().effective_diameter_mm;
    apply_fault(f, robot, drives);
    auto next = RobotModel::create(robot, drives);
    if (!next) return fail("sim fault at " + std::to_string(f.at_s) + " s: " + next.error().message);
    phases.push_back({f.at_s, std::move(*next)});
  }
  return SimRobot(std::move(*nominal), std::move(phases), std::move(creeps), g.cable_stiffness_N_per_mm,
                  nominal_robot.external_force_N);
}

const RobotModel& SimRobot::truth_at(double t_s) const {
  std::size_t k = 0;
  while (k + 1 < phases_.size() && phases_[k + 1].from_s <= t_s) ++k;
  return phases_[k].truth;
}

CableLengths SimRobot::paid_out_mm(const MotorSteps& steps, double t_s) const {
  CableLengths l = truth_at(t_s).lengths_for_steps(steps);
  for (const SimFault& c : creeps_) {
    const double f = std::clamp((t_s - c.at_s) / c.duration_s, 0.0, 1.0);
    l[c.index] += f * c.amount.x();
  }
  return l;
}

SimRobotPose SimRobot::pose_for_steps(const MotorSteps& steps, const Eigen::Vector2d& guess_mm, double t_s) const {
  const RobotModel& model = truth_at(t_s);
  SimRobotPose out;
  out.paid_out_mm = paid_out_mm(steps, t_s);
  const CableLengths& rest = out.paid_out_mm;
  const double k = stiffness_N_per_mm_;
  // Start from the least-squares pose: exact for consistent lengths, close otherwise.
  Eigen::Vector2d p = model.forward(rest, guess_mm, 30).pose_mm;
  auto energy = [&](const Eigen::Vector2d& q) {
    double e = -force_N_.dot(q);
    for (int i = 0; i < kCables; ++i) {
      const double s = model.cable(i, q).length_mm - rest[i];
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
      const CableGeometry c = model.cable(i, p);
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
    const CableGeometry c = model.cable(i, p);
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
