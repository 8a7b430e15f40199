// Speed profile along arc length: per-piece limits, corner speeds, forward/backward passes,
// trapezoids. See control/trajectory.hpp for the rules.
#include <algorithm>
#include <cmath>

#include "cdpr/control/trajectory_detail.hpp"
#include "cdpr/core/units.hpp"

namespace cdpr::control::trajectory_detail {

namespace {

struct PieceLimits {
  double v_mm_s = 0;   ///< speed limit on the piece
  double a_mm_s2 = 0;  ///< tangential acceleration available on the piece
};

PieceLimits limits_of(const PathPiece& piece, const MotionConfig& m) {
  // Every cable's rate is the projection of the effector velocity on that cable's unit
  // direction, so |dL_i/dt| <= |v|: capping the speed caps every cable speed.
  const double v = std::min(m.max_speed_mm_s, m.max_cable_speed_mm_s);
  if (piece.kind == PathPieceKind::line) return {v, m.max_accel_mm_s2};
  // On an arc the centripetal part v^2/r is capped at a/sqrt(2), and the tangential part gets
  // what is left of the budget, so |a_t + a_n| <= max_accel at any speed up to the limit.
  const double v_arc = std::min(v, std::sqrt(m.max_accel_mm_s2 * piece.radius_mm / std::numbers::sqrt2));
  const double a_n = v_arc * v_arc / piece.radius_mm;
  const double a_t = std::sqrt(std::max(0.0, m.max_accel_mm_s2 * m.max_accel_mm_s2 - a_n * a_n));
  return {v_arc, a_t};
}

double corner_speed(const PathPiece& in, const PathPiece& out, const MotionConfig& m, double v_limit) {
  const Eigen::Vector2d t0 = in.tangent(in.length_mm());
  const Eigen::Vector2d t1 = out.tangent(0);
  const double turn_rad = std::acos(std::clamp(t0.dot(t1), -1.0, 1.0));
  if (turn_rad < 1e-9) return v_limit;  // tangent-continuous: no velocity jump at all
  if (turn_rad >= deg_to_rad(m.corner_stop_angle_deg)) return 0.0;
  // |v t1 - v t0| = 2 v sin(turn/2) <= allowed jump.
  return std::min(v_limit, m.corner_speed_jump_mm_s / (2.0 * std::sin(turn_rad / 2.0)));
}

}  // namespace

Result<std::vector<PieceProfile>> plan_profile(const Path& path, const MotionConfig& m) {
  if (!(m.max_speed_mm_s > 0) || !(m.max_accel_mm_s2 > 0) || !(m.max_cable_speed_mm_s > 0)) {
    return fail("trajectory: speed, cable speed and acceleration limits must be positive");
  }
  const std::size_t n = path.pieces.size();
  std::vector<PieceLimits> lim(n);
  std::vector<PieceProfile> prof(n);
  for (std::size_t i = 0; i < n; ++i) {
    lim[i] = limits_of(path.pieces[i], m);
    prof[i].length_mm = path.pieces[i].length_mm();
    prof[i].v_limit_mm_s = lim[i].v_mm_s;
    prof[i].accel_mm_s2 = lim[i].a_mm_s2;
  }
  // v[i] = speed at the start of piece i; v[n] = 0 (end at rest), v[0] = 0 (start at rest).
  std::vector<double> v(n + 1, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    v[i] = corner_speed(path.pieces[i - 1], path.pieces[i], m, std::min(lim[i - 1].v_mm_s, lim[i].v_mm_s));
  }
  // Forward pass (can we accelerate to it?) and backward pass (can we brake from it?).
  for (std::size_t i = 0; i < n; ++i) {
    v[i + 1] = std::min(v[i + 1], std::sqrt(v[i] * v[i] + 2.0 * lim[i].a_mm_s2 * prof[i].length_mm));
  }
  for (std::size_t i = n; i-- > 0;) {
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2.0 * lim[i].a_mm_s2 * prof[i].length_mm));
  }
  double t = 0;
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) {
    PieceProfile& p = prof[i];
    const double a = p.accel_mm_s2;
    const double L = p.length_mm;
    p.t0_s = t;
    p.s0_mm = s;
    p.v0_mm_s = v[i];
    p.v1_mm_s = v[i + 1];
    const double v0 = p.v0_mm_s;
    const double v1 = p.v1_mm_s;
    const double vp = std::min(p.v_limit_mm_s, std::sqrt((2.0 * a * L + v0 * v0 + v1 * v1) / 2.0));
    p.v_peak_mm_s = std::max({vp, v0, v1});
    p.t_accel_s = (p.v_peak_mm_s - v0) / a;
    p.t_decel_s = (p.v_peak_mm_s - v1) / a;
    const double d_acc = (p.v_peak_mm_s * p.v_peak_mm_s - v0 * v0) / (2.0 * a);
    const double d_dec = (p.v_peak_mm_s * p.v_peak_mm_s - v1 * v1) / (2.0 * a);
    const double d_cruise = std::max(0.0, L - d_acc - d_dec);
    p.t_cruise_s = p.v_peak_mm_s > 0 ? d_cruise / p.v_peak_mm_s : 0.0;
    t += p.duration_s();
    s += L;
  }
  return prof;
}

ProfileState state_at(const PieceProfile& p, double tau) {
  const double a = p.accel_mm_s2;
  const double v0 = p.v0_mm_s;
  const double vp = p.v_peak_mm_s;
  tau = std::clamp(tau, 0.0, p.duration_s());
  if (tau <= p.t_accel_s) return {v0 * tau + 0.5 * a * tau * tau, v0 + a * tau, a};
  const double s_acc = v0 * p.t_accel_s + 0.5 * a * p.t_accel_s * p.t_accel_s;
  const double t_cr = tau - p.t_accel_s;
  if (t_cr <= p.t_cruise_s) return {s_acc + vp * t_cr, vp, 0.0};
  const double s_cr = s_acc + vp * p.t_cruise_s;
  const double td = std::min(tau - p.t_accel_s - p.t_cruise_s, p.t_decel_s);
  const double s_now = std::min(p.length_mm, s_cr + vp * td - 0.5 * a * td * td);
  // At the very end the piece stops decelerating (rest, or the next piece takes over).
  return {s_now, vp - a * td, td < p.t_decel_s ? -a : 0.0};
}

double time_at(const PieceProfile& p, double s) {
  const double a = p.accel_mm_s2;
  const double v0 = p.v0_mm_s;
  const double vp = p.v_peak_mm_s;
  // The piece end exactly (inverting near a stop loses half the digits to the square root).
  if (s >= p.length_mm) return p.duration_s();
  s = std::max(s, 0.0);
  const double s_acc = v0 * p.t_accel_s + 0.5 * a * p.t_accel_s * p.t_accel_s;
  if (s <= s_acc) {
    // v0 tau + a tau^2 / 2 = s, the root written without cancellation.
    const double disc = std::sqrt(v0 * v0 + 2.0 * a * s);
    return (v0 + disc) > 0 ? 2.0 * s / (v0 + disc) : 0.0;
  }
  const double s_cr = s_acc + vp * p.t_cruise_s;
  if (s <= s_cr) return p.t_accel_s + (s - s_acc) / vp;
  // vp td - a td^2 / 2 = s - s_cr  ->  td = 2 ds / (vp + sqrt(vp^2 - 2 a ds)).
  const double ds = s - s_cr;
  const double disc = std::sqrt(std::max(0.0, vp * vp - 2.0 * a * ds));
  const double td = (vp + disc) > 0 ? 2.0 * ds / (vp + disc) : p.t_decel_s;
  return p.t_accel_s + p.t_cruise_s + std::min(td, p.t_decel_s);
}

}  // namespace cdpr::control::trajectory_detail
