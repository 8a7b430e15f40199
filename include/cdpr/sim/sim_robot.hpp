// The simulated robot behind the simulated board: a hidden true geometry (config sim.true_geometry:
// anchors, winding diameters and zero-step lengths that differ from the nominal robot:/drives:)
// turns motor positions into the true end-effector pose, which the simulated camera renders. The
// true robot may change while the simulator runs (sim.faults: creep, slip, a drum's layer, an
// anchor moving), for the drift monitor to find.
//
// Cable model (simple on purpose): each cable is a one-sided spring of stiffness k (N/mm) and
// rest length = the length its drum has paid out. The pose is where the taut cables balance the
// external force (gravity): min sum k/2 max(0, |attach - anchor| - L)^2 - F.p. A consistent set of
// lengths gives the FK pose (sagging by F/k); a cable paid out too far goes slack (tension 0),
// one wound in too far stretches. Pure computation, const methods from any thread, no allocation.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "cdpr/robot/robot_model.hpp"
#include "cdpr/robot/robot_options.hpp"
#include "cdpr/sim/sim_options.hpp"

namespace cdpr::sim {

struct SimRobotPose {
  Eigen::Vector2d pose_mm = Eigen::Vector2d::Zero();
  CableLengths paid_out_mm = CableLengths::Zero();  ///< rest lengths from the motor positions
  CableLengths span_mm = CableLengths::Zero();      ///< anchor-to-attachment distance at the pose
  CableLengths slack_mm = CableLengths::Zero();     ///< paid out - span where positive
  CableLengths stretch_mm = CableLengths::Zero();   ///< span - paid out where positive
  CableLengths tension_N = CableLengths::Zero();
  int taut_cables = 0;
  /// False when the taut cables cannot hold the platform (it would fall): pose is the last iterate.
  bool supported = false;
};

class SimRobot {
 public:
  /// The true robot for a nominal config (robot:, drives:, sim.true_geometry, sim.faults).
  static Result<SimRobot> create(const RobotConfig& robot, const DrivesConfig& drives, const SimConfig& sim);

  /// Seconds since the simulator started: before every fault.
  static constexpr double kBeforeFaults_s = -1e300;

  const RobotModel& nominal() const { return nominal_; }
  /// The true robot before any fault (sim.true_geometry).
  const RobotModel& truth() const { return phases_.front().truth; }
  /// The true robot at `t_s` with the sudden faults (slip, drum, anchor) that happened by then;
  /// creep is in paid_out_mm().
  const RobotModel& truth_at(double t_s) const;
  /// Cable paid out by each drum at these motor positions (true diameters and zero lengths, the
  /// faults by `t_s`).
  CableLengths paid_out_mm(const MotorSteps& steps, double t_s = kBeforeFaults_s) const;
  /// The platform pose and cable state for these motor positions at `t_s` (seconds since the
  /// simulator started); `guess_mm` speeds it up.
  SimRobotPose pose_for_steps(const MotorSteps& steps, const Eigen::Vector2d& guess_mm,
                              double t_s = kBeforeFaults_s) const;
  SimRobotPose pose_for_steps(const MotorSteps& steps) const { return pose_for_steps(steps, truth().home_mm()); }

 private:
  /// The true robot from `from_s` on (the sudden faults up to then applied).
  struct Phase {
    double from_s;
    RobotModel truth;
  };
  SimRobot(RobotModel nominal, std::vector<Phase> phases, std::vector<SimFault> creeps, double k, Eigen::Vector2d force)
      : nominal_(std::move(nominal)), phases_(std::move(phases)), creeps_(std::move(creeps)), stiffness_N_per_mm_(k),
        force_N_(force) {}
  RobotModel nominal_;
  std::vector<Phase> phases_;  ///< by from_s; the first is the fault-free truth
  std::vector<SimFault> creeps_;
  double stiffness_N_per_mm_;
  Eigen::Vector2d force_N_;
};

}  // namespace cdpr::sim
