// Cable-space segmentation: each segment is a straight line in cable space between two targets
// on the step grid; its end is pushed as far along the path as the deviation tolerance and the
// segment time allow (grow by 2, halve on failure).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "cdpr/control/trajectory_detail.hpp"

namespace cdpr::control::trajectory_detail {

namespace {

// Interior chord samples: the deviation along a chord is a smooth bulge plus the linear blend of
// the two end roundings, so 16 samples find its maximum to a small fraction of itself.
constexpr int kChordSamples = 16;
// ... and what sampling can miss between them is below 1% of the tolerance, which is kept free.
constexpr double kToleranceUse = 0.99;
constexpr double kMinSegmentMm = 1e-4;
// An arc segment spans at most this angle, so the path part it is checked against never comes
// back near itself.
constexpr double kMaxArcSpanRad = 0.5;

CableSegment make_segment(const RobotModel& model, const MotorSteps& steps, const MotorSteps& prev_steps,
                          double t_start, double t_end, double s_end, const Eigen::Vector2d& pose, double dev) {
  CableSegment seg;
  seg.steps = steps;
  seg.lengths_mm = model.lengths_for_steps(steps);
  seg.axis_mm = model.axis_mm_for_steps(steps);
  double sq = 0;
  for (int i = 0; i < kCables; ++i) {
    const double d = static_cast<double>(steps[i] - prev_steps[i]) / model.steps_per_mm(i);
    sq += d * d;
  }
  seg.duration_s = t_end - t_start;
  seg.end_time_s = t_end;
  seg.end_s_mm = s_end;
  seg.end_pose_mm = pose;
  seg.feed_mm_min = seg.duration_s > 0 ? std::sqrt(sq) / seg.duration_s * 60.0 : 0.0;
  seg.deviation_mm = dev;
  return seg;
}

}  // namespace

double chord_deviation_mm(const RobotModel& model, const CableLengths& from, const CableLengths& to,
                          const Eigen::Vector2d& guess_mm, const PathPiece& piece, double s0_mm, double s1_mm,
                          int samples) {
  // Both directions: every executed point near the path part, and the path part near the executed
  // curve (so a chord cannot skip a stretch of path that doubles back, like a whole circle).
  constexpr int kMaxSamples = 64;
  samples = std::clamp(samples, 1, kMaxSamples);
  std::array<Eigen::Vector2d, kMaxSamples + 1> executed;
  double worst = 0;
  Eigen::Vector2d guess = guess_mm;
  for (int k = 0; k <= samples; ++k) {
    const double lambda = static_cast<double>(k) / samples;
    const CableLengths l = (1.0 - lambda) * from + lambda * to;
    const ForwardResult fk = model.forward(l, guess);
    if (!fk.converged) return -1.0;
    guess = fk.pose_mm;
    executed[static_cast<std::size_t>(k)] = fk.pose_mm;
    if (k > 0) worst = std::max(worst, piece.distance_mm(fk.pose_mm, s0_mm, s1_mm));
  }
  for (int q = 1; q < 8; ++q) {
    const Eigen::Vector2d p = piece.point(s0_mm + (s1_mm - s0_mm) * q / 8.0);
    double d = std::numeric_limits<double>::infinity();
    for (int k = 1; k <= samples; ++k) {
      const Eigen::Vector2d& a = executed[static_cast<std::size_t>(k) - 1];
      const Eigen::Vector2d ab = executed[static_cast<std::size_t>(k)] - a;
      const double n2 = ab.squaredNorm();
      const double t = n2 > 0 ? std::clamp((p - a).dot(ab) / n2, 0.0, 1.0) : 0.0;
      d = std::min(d, (p - (a + t * ab)).norm());
    }
    worst = std::max(worst, d);
  }
  return worst;
}

Result<std::vector<CableSegment>> make_segments(const RobotModel& model, const MotionConfig& motion, const Path& path,
                                                const std::vector<PieceProfile>& profile) {
  std::vector<CableSegment> segs;
  MotorSteps prev_steps = model.steps_for_pose(path.start_mm);
  CableLengths prev_lengths = model.lengths_for_steps(prev_steps);
  Eigen::Vector2d prev_pose = path.start_mm;
  MotorSteps before_last = prev_steps;  // steps at the start of segs.back()
  double t_prev_end = 0;                // trajectory time at the end of segs.back()
  const double tol = motion.deviation_tolerance_mm;
  for (std::size_t i = 0; i < path.pieces.size(); ++i) {
    const PathPiece& piece = path.pieces[i];
    const PieceProfile& prof = profile[i];
    const double len = piece.length_mm();
    double s_a = 0;
    const double h_max = piece.kind == PathPieceKind::arc ? kMaxArcSpanRad * piece.radius_mm : len;
    double h = h_max;
    while (s_a < len) {
      const double t_a = time_at(prof, s_a);  // local to the piece
      // The time cap: no segment longer than max_segment_time_s of planned motion.
      const double s_time = state_at(prof, t_a + motion.max_segment_time_s).s_mm;
      double s_b = std::min({len, s_a + h, std::max(s_time, s_a + kMinSegmentMm)});
      // A sliver left before the piece end would become a G1 of a step or two: take it now if it
      // lasts under a quarter of the segment time (if the whole rest fails the deviation check,
      // halving splits it instead).
      if (s_b < len && prof.duration_s() - time_at(prof, s_b) < 0.25 * motion.max_segment_time_s) s_b = len;
      for (;;) {
        const Eigen::Vector2d pose_b = piece.point(s_b);
        const MotorSteps steps_b = model.steps_for_pose(pose_b);
        const CableLengths lengths_b = model.lengths_for_steps(steps_b);
        const double dev =
            chord_deviation_mm(model, prev_lengths, lengths_b, prev_pose, piece, s_a, s_b, kChordSamples);
        if (dev >= 0 && dev <= kToleranceUse * tol) {
          const double t_b = prof.t0_s + time_at(prof, s_b);
          if (steps_b != prev_steps) {
            before_last = prev_steps;
            segs.push_back(make_segment(model, steps_b, prev_steps, t_prev_end, t_b, prof.s0_mm + s_b, pose_b, dev));
            t_prev_end = t_b;
          } else if (!segs.empty()) {
            // No step changes: a G1 without motion would be dropped by the board, so its time
            // belongs to the previous segment. (Before the first segment, to the next one.)
            CableSegment& last = segs.back();
            last = make_segment(model, last.steps, before_last, last.end_time_s - last.duration_s, t_b,
                                prof.s0_mm + s_b, pose_b, std::max(last.deviation_mm, dev));
            t_prev_end = t_b;
          }
          h = std::min(h_max, 2.0 * (s_b - s_a));
          s_a = s_b;
          prev_steps = steps_b;
          prev_lengths = lengths_b;
          prev_pose = pose_b;
          break;
        }
        const double next = s_a + (s_b - s_a) / 2.0;
        if (next - s_a < kMinSegmentMm) {
          char buf[256];
          std::snprintf(
              buf, sizeof buf,
              "%s: cannot keep within %.4f mm of the path at %.3f mm along it (pose %.3f, %.3f mm): %s",
              path.name.c_str(), tol, prof.s0_mm + s_a, prev_pose.x(), prev_pose.y(),
              dev < 0 ? "forward kinematics does not converge there" : "tolerance below what the step grid allows");
          return fail(buf);
        }
        s_b = next;
      }
    }
  }
  return segs;
}

}  // namespace cdpr::control::trajectory_detail
