// Trajectories: a geometric path (control/path.hpp) with a speed profile, and its conversion
// into the cable-space segments a grbl board executes (one G1 line each).
//
// Timing: trapezoidal speed along the path's arc length, per piece, within motion.max_speed_mm_s,
// motion.max_cable_speed_mm_s and motion.max_accel_mm_s2 (on arcs the centripetal acceleration
// counts too: |a| <= max_accel everywhere inside a piece). Corners between pieces are passed at the
// speed whose velocity-vector jump stays within motion.corner_speed_jump_mm_s; corners turning by
// motion.corner_stop_angle_deg or more stop. The path starts and ends at rest.
//
// Segments: a board moves all four axes linearly between two targets, which is a straight line in
// cable space, not on the plane; segment ends are chosen adaptively so that the forward
// kinematics along every chord (targets rounded to whole steps, as the firmware does) stays within
// motion.deviation_tolerance_mm of the intended path. Steps are computed from absolute targets
// (RobotModel::steps_for_lengths), never accumulated; the last segment ends exactly on
// steps_for_pose(path end).
//
// Feasibility: the whole path is checked (check_pose_feasible, every motion.feasibility_step_mm and
// at every segment end) before anything is returned, so an infeasible path is refused whole.
//
// Threads: plan() allocates and may take milliseconds: call it when a command arrives, not in the
// control loop. A planned Trajectory is immutable; sample() and segment_index_at() never allocate
// and are safe from any thread (the control thread samples at its rate).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <vector>

#include "cdpr/control/motion_options.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::control {

/// The planned state at one time.
struct TrajectorySample {
  double t_s = 0;
  double s_mm = 0;  ///< arc length travelled along the path
  Eigen::Vector2d pose_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mm_s = Eigen::Vector2d::Zero();
  Eigen::Vector2d accel_mm_s2 = Eigen::Vector2d::Zero();
  bool done = false;  ///< t_s >= duration: at rest at the end
};

/// One G1 line: everything about the segment's end, and how fast to get there.
struct CableSegment {
  /// Absolute motor targets at the segment end (RobotModel::steps_for_lengths of the planned pose).
  MotorSteps steps{};
  /// Axis words X Y Z A in mm: steps / steps_per_mm, so on the board's step grid. Print them with
  /// at least 4 decimals so the firmware rounds back to exactly `steps`.
  std::array<double, kCables> axis_mm{};
  /// Absolute cable lengths the targets stand for (lengths_for_steps(steps)), mm.
  CableLengths lengths_mm = CableLengths::Zero();
  /// Feed rate for the G1 line: Euclidean norm of the four axis deltas / duration, mm/min.
  double feed_mm_min = 0;
  double duration_s = 0;  ///< planned duration of this segment
  double end_time_s = 0;  ///< planned time at the segment end, from the trajectory start
  double end_s_mm = 0;    ///< arc length at the segment end
  Eigen::Vector2d end_pose_mm = Eigen::Vector2d::Zero();  ///< planned (ideal) pose at the end
  /// Largest distance found between the executed chord (FK, step-rounded) and the path, mm.
  double deviation_mm = 0;
};

/// Speed profile of one path piece (trapezoid, possibly without cruise): exposed for reports/tests.
struct PieceProfile {
  double t0_s = 0;   ///< start time of the piece
  double s0_mm = 0;  ///< arc length at the piece start
  double length_mm = 0;
  double v0_mm_s = 0;      ///< speed entering the piece
  double v_peak_mm_s = 0;  ///< cruise (or peak) speed
  double v1_mm_s = 0;      ///< speed leaving the piece
  double accel_mm_s2 = 0;  ///< tangential acceleration used on the piece
  double t_accel_s = 0, t_cruise_s = 0, t_decel_s = 0;
  double v_limit_mm_s = 0;  ///< the speed limit of the piece (speed, cable speed, centripetal)
  double duration_s() const { return t_accel_s + t_cruise_s + t_decel_s; }
};

class Trajectory {
 public:
  /// Plans `path` for `model` under `motion`. Fails (whole, nothing partial) on an infeasible
  /// pose anywhere along the path, with a reason naming the path, the arc length and the pose,
  /// or on limits that cannot be met (non-positive limits, a chord that cannot be made short enough).
  static Result<Trajectory> plan(const RobotModel& model, const MotionConfig& motion, Path path);

  double duration_s() const { return duration_s_; }
  double length_mm() const { return path_.length_mm(); }
  const Path& path() const { return path_; }
  const std::vector<PieceProfile>& profile() const { return profile_; }
  /// Cable-space segments in order; empty for a zero-length path.
  const std::vector<CableSegment>& segments() const { return segments_; }
  /// Motor steps the trajectory starts from: steps_for_pose(path start). The board should be there.
  const MotorSteps& start_steps() const { return start_steps_; }
  const MotorSteps& end_steps() const { return end_steps_; }

  /// The planned state at time t (clamped to [0, duration]). No allocation, O(log pieces).
  TrajectorySample sample(double t_s) const;
  /// Index of the segment being executed at time t (the first whose end_time_s >= t); segments().size()
  /// when t is past the end. No allocation.
  std::size_t segment_index_at(double t_s) const;

 private:
  Path path_;
  std::vector<PieceProfile> profile_;
  std::vector<CableSegment> segments_;
  MotorSteps start_steps_{};
  MotorSteps end_steps_{};
  double duration_s_ = 0;
};

}  // namespace cdpr::control
