// Building blocks of control/trajectory.hpp, shared by its source files and tests: the speed
// profile along arc length and the cable-space segmentation. Pure; planning-time only (allocates).
#pragma once

#include <vector>

#include "cdpr/control/trajectory.hpp"

namespace cdpr::control::trajectory_detail {

/// Trapezoidal profiles of every piece, with corner speeds (see trajectory.hpp). Fails on
/// non-positive limits.
Result<std::vector<PieceProfile>> plan_profile(const Path& path, const MotionConfig& motion);

/// Within one piece profile: arc length travelled, speed and tangential acceleration at local time tau.
struct ProfileState {
  double s_mm = 0;
  double v_mm_s = 0;
  double a_mm_s2 = 0;
};
ProfileState state_at(const PieceProfile& p, double tau_s);
/// Inverse of state_at: local time at which local arc length s is reached.
double time_at(const PieceProfile& p, double s_mm);

/// Workspace and tension feasibility of the whole path; the error names where.
Result<void> check_path_feasible(const RobotModel& model, const MotionConfig& motion, const Path& path);

/// Adaptive cable-space segments for a profiled path (see trajectory.hpp).
Result<std::vector<CableSegment>> make_segments(const RobotModel& model, const MotionConfig& motion, const Path& path,
                                                const std::vector<PieceProfile>& profile);

/// Largest distance between the FK of the straight cable-space chord from `from` to `to`
/// (evaluated at `samples` - 1 interior points and at `to`) and piece `piece` of the path
/// restricted to arc lengths [s0_mm, s1_mm]. Negative if the forward kinematics failed.
double chord_deviation_mm(const RobotModel& model, const CableLengths& from, const CableLengths& to,
                          const Eigen::Vector2d& guess_mm, const PathPiece& piece, double s0_mm, double s1_mm,
                          int samples);

}  // namespace cdpr::control::trajectory_detail
