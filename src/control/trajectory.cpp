// Trajectory planning (feasibility, profile, segments) and sampling.
#include "cdpr/control/trajectory.hpp"

#include <algorithm>

#include "cdpr/control/trajectory_detail.hpp"

namespace cdpr::control {

using namespace trajectory_detail;

Result<Trajectory> Trajectory::plan(const RobotModel& model, const MotionConfig& motion, Path path) {
  if (!(motion.deviation_tolerance_mm > 0) || !(motion.max_segment_time_s > 0) || !(motion.feasibility_step_mm > 0)) {
    return fail("trajectory: deviation tolerance, segment time and feasibility step must be positive");
  }
  if (auto ok = check_path_feasible(model, motion, path); !ok) return std::unexpected(ok.error());
  auto profile = plan_profile(path, motion);
  if (!profile) return std::unexpected(profile.error());
  auto segments = make_segments(model, motion, path, *profile);
  if (!segments) return std::unexpected(segments.error());
  Trajectory t;
  t.start_steps_ = model.steps_for_pose(path.start_mm);
  t.end_steps_ = segments->empty() ? t.start_steps_ : segments->back().steps;
  t.duration_s_ = profile->empty() ? 0.0 : profile->back().t0_s + profile->back().duration_s();
  t.path_ = std::move(path);
  t.profile_ = std::move(*profile);
  t.segments_ = std::move(*segments);
  return t;
}

TrajectorySample Trajectory::sample(double t_s) const {
  TrajectorySample out;
  out.t_s = t_s;
  if (profile_.empty() || !(t_s < duration_s_)) {
    // Past the end (or NaN): at rest at the end.
    out.t_s = profile_.empty() ? t_s : std::max(t_s, duration_s_);
    out.s_mm = profile_.empty() ? 0.0 : profile_.back().s0_mm + profile_.back().length_mm;  // O(1), no walk
    out.pose_mm = path_.end_mm();
    out.done = true;
    return out;
  }
  t_s = std::max(t_s, 0.0);
  // The last piece starting at or before t.
  const auto it = std::upper_bound(profile_.begin(), profile_.end(), t_s,
                                   [](double t, const PieceProfile& p) { return t < p.t0_s; });
  const std::size_t i = it == profile_.begin() ? 0 : static_cast<std::size_t>(it - profile_.begin()) - 1;
  const PieceProfile& p = profile_[i];
  const PathPiece& piece = path_.pieces[i];
  const ProfileState st = state_at(p, t_s - p.t0_s);
  const Eigen::Vector2d tangent = piece.tangent(st.s_mm);
  out.s_mm = p.s0_mm + st.s_mm;
  out.pose_mm = piece.point(st.s_mm);
  out.velocity_mm_s = st.v_mm_s * tangent;
  out.accel_mm_s2 = st.a_mm_s2 * tangent;
  if (piece.kind == PathPieceKind::arc) {
    // Centripetal part, toward the centre.
    out.accel_mm_s2 += (st.v_mm_s * st.v_mm_s / piece.radius_mm) * (piece.center_mm - out.pose_mm) / piece.radius_mm;
  }
  return out;
}

std::size_t Trajectory::segment_index_at(double t_s) const {
  const auto it = std::lower_bound(segments_.begin(), segments_.end(), t_s,
                                   [](const CableSegment& s, double t) { return s.end_time_s < t; });
  return static_cast<std::size_t>(it - segments_.begin());
}

}  // namespace cdpr::control
