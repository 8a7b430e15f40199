// Trajectories against ground truth: the executed Cartesian path (forward kinematics along every
// straight cable-space chord between step-rounded targets, sampled densely) stays within the
// tolerance of the ideal shape; sampled timing never exceeds the speed, cable-speed and
// acceleration limits; the end lands exactly on steps_for_pose(end); infeasible paths are refused whole.
#include "cdpr/control/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include "cdpr/config/config.hpp"
#include "cdpr/control/trajectory_detail.hpp"
#include "cdpr/core/units.hpp"
#include "cdpr/robot/tensions.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::control {
namespace {

using Vec = Eigen::Vector2d;
using IdealDistance = std::function<double(const Vec&)>;

Config default_config() { return load_config(CDPR_SOURCE_DIR "/config/default.yaml"); }

RobotModel model_of(const Config& c) {
  auto m = RobotModel::create(c.robot, c.drives);
  EXPECT_TRUE(m.has_value());
  return *m;
}

double dist_to_segment(const Vec& p, const Vec& a, const Vec& b) {
  const Vec ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

IdealDistance polyline_distance(std::vector<Vec> pts) {
  return [pts](const Vec& p) {
    double d = 1e300;
    for (std::size_t i = 1; i < pts.size(); ++i) d = std::min(d, dist_to_segment(p, pts[i - 1], pts[i]));
    return d;
  };
}

IdealDistance circle_distance(Vec c, double r) {
  return [c, r](const Vec& p) { return std::abs((p - c).norm() - r); };
}

// Worst distance from the ideal shape of the pose the board actually produces: it moves all four
// axes linearly between consecutive step targets; FK of 200 points along each chord.
double executed_deviation_mm(const RobotModel& model, const Trajectory& traj, const IdealDistance& ideal) {
  double worst = 0;
  MotorSteps prev = traj.start_steps();
  Vec guess = traj.path().start_mm;
  for (const CableSegment& seg : traj.segments()) {
    const CableLengths a = model.lengths_for_steps(prev);
    const CableLengths b = model.lengths_for_steps(seg.steps);
    for (int k = 0; k <= 200; ++k) {
      const double lambda = k / 200.0;
      const ForwardResult fk = model.forward((1 - lambda) * a + lambda * b, guess);
      EXPECT_TRUE(fk.converged);
      guess = fk.pose_mm;
      worst = std::max(worst, ideal(fk.pose_mm));
    }
    prev = seg.steps;
  }
  return worst;
}

struct SampledLimits {
  double max_speed = 0, max_accel = 0, max_cable_speed = 0;
};

// Finite differences of sampled poses; windows containing one of `skip_times_s` (polyline corners
// passed at speed, where the velocity jumps by design) are left out of the acceleration.
SampledLimits sampled_limits(const RobotModel& model, const Trajectory& traj, double dt,
                             const std::vector<double>& skip_times_s = {}) {
  SampledLimits out;
  const int n = static_cast<int>(std::ceil(traj.duration_s() / dt)) + 2;
  std::vector<Vec> p(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) p[static_cast<std::size_t>(k)] = traj.sample(k * dt).pose_mm;
  for (int k = 0; k + 1 < n; ++k) {
    const Vec& a = p[static_cast<std::size_t>(k)];
    const Vec& b = p[static_cast<std::size_t>(k) + 1];
    out.max_speed = std::max(out.max_speed, (b - a).norm() / dt);
    const CableLengths dl = model.lengths_mm(b) - model.lengths_mm(a);
    out.max_cable_speed = std::max(out.max_cable_speed, dl.cwiseAbs().maxCoeff() / dt);
  }
  for (int k = 1; k + 1 < n; ++k) {
    const double t0 = (k - 1) * dt;
    const double t1 = (k + 1) * dt;
    bool skip = false;
    for (double ts : skip_times_s) skip = skip || (ts > t0 - 1e-12 && ts < t1 + 1e-12);
    if (skip) continue;
    const Vec acc = (p[static_cast<std::size_t>(k) + 1] - 2.0 * p[static_cast<std::size_t>(k)] +
                     p[static_cast<std::size_t>(k) - 1]) /
                    (dt * dt);
    out.max_accel = std::max(out.max_accel, acc.norm());
  }
  return out;
}

void expect_within_limits(const RobotModel& model, const MotionConfig& m, const Trajectory& traj,
                          const std::vector<double>& skip = {}) {
  const SampledLimits s = sampled_limits(model, traj, 1e-3, skip);
  EXPECT_LE(s.max_speed, m.max_speed_mm_s * (1 + 1e-9) + 1e-6);
  EXPECT_LE(s.max_accel, m.max_accel_mm_s2 * (1 + 1e-6) + 1e-3);
  EXPECT_LE(s.max_cable_speed, m.max_cable_speed_mm_s * (1 + 1e-9) + 1e-6);
  // The limits are reached, not just respected with a huge margin (the profile is not timid).
  double v_limit = 0;
  for (const PieceProfile& p : traj.profile()) v_limit = std::max(v_limit, p.v_limit_mm_s);
  EXPECT_LE(v_limit, std::min(m.max_speed_mm_s, m.max_cable_speed_mm_s));
  EXPECT_GT(s.max_speed, 0.5 * v_limit);
}

void expect_segments_consistent(const RobotModel& model, const MotionConfig& m, const Trajectory& traj) {
  ASSERT_FALSE(traj.segments().empty());
  MotorSteps prev = traj.start_steps();
  double t = 0;
  for (const CableSegment& seg : traj.segments()) {
    double sq = 0;
    for (int i = 0; i < kCables; ++i) {
      // Axis words on the step grid, and still exactly on it when printed with 4 decimals.
      EXPECT_EQ(std::llround(seg.axis_mm[i] * model.steps_per_mm(i)), seg.steps[i]);
      const double printed = std::round(seg.axis_mm[i] * 1e4) / 1e4;
      EXPECT_EQ(std::llround(printed * model.steps_per_mm(i)), seg.steps[i]);
      const double d = static_cast<double>(seg.steps[i] - prev[i]) / model.steps_per_mm(i);
      sq += d * d;
      // Average cable speed over the segment within the limit.
      EXPECT_LE(std::abs(static_cast<double>(seg.steps[i] - prev[i])) / model.steps_per_mm(i) / seg.duration_s,
                m.max_cable_speed_mm_s * 1.001 + 1e-3);
    }
    EXPECT_NE(seg.steps, prev) << "a segment without motion";
    EXPECT_GT(seg.duration_s, 0);
    // Up to a quarter more where a sliver before a corner is merged into the last segment.
    EXPECT_LE(seg.duration_s, m.max_segment_time_s * 1.25 + 1e-12);
    // The board's feed over the 4-axis norm takes exactly the planned duration.
    EXPECT_NEAR(seg.feed_mm_min / 60.0 * seg.duration_s, std::sqrt(sq), 1e-9);
    EXPECT_NEAR(seg.end_time_s, t + seg.duration_s, 1e-9);
    EXPECT_LE(seg.deviation_mm, m.deviation_tolerance_mm);
    const CableLengths l = model.lengths_for_steps(seg.steps);
    EXPECT_LT((l - seg.lengths_mm).cwiseAbs().maxCoeff(), 1e-12);
    t = seg.end_time_s;
    prev = seg.steps;
  }
  EXPECT_NEAR(t, traj.duration_s(), 1e-9);
  // The end is exactly the absolute target of the end pose, never accumulated.
  EXPECT_EQ(traj.segments().back().steps, model.steps_for_pose(traj.path().end_mm()));
  EXPECT_EQ(traj.end_steps(), model.steps_for_pose(traj.path().end_mm()));
}

// The default config, and one where only the deviation tolerance limits the segment length (with
// the default 0.05 s cap most chords are short enough anyway).
std::vector<Config> configs_to_test() {
  std::vector<Config> out{default_config(), default_config()};
  out[1].motion.max_segment_time_s = 5.0;
  return out;
}

TEST(Trajectory, LineStaysOnTheLineWithinLimits) {
  for (const Config& c : configs_to_test()) {
    const RobotModel model = model_of(c);
    const Vec a(150, 150), b(800, 700);
    auto traj = Trajectory::plan(model, c.motion, make_line(a, b));
    ASSERT_TRUE(traj) << traj.error().message;
    EXPECT_LE(executed_deviation_mm(model, *traj, polyline_distance({a, b})), c.motion.deviation_tolerance_mm);
    expect_within_limits(model, c.motion, *traj);
    expect_segments_consistent(model, c.motion, *traj);
    // A long line cruises at the speed limit: v^2/a to ramp up and down plus the cruise.
    const double len = (b - a).norm();
    const double v = c.motion.max_speed_mm_s, acc = c.motion.max_accel_mm_s2;
    EXPECT_NEAR(traj->duration_s(), len / v + v / acc, 1e-9);
  }
}

TEST(Trajectory, CircleStaysOnTheCircleWithinLimits) {
  for (const Config& c : configs_to_test()) {
    const RobotModel model = model_of(c);
    for (double r : {50.0, 100.0, 300.0}) {
      const Vec center(470, 450);
      auto circle = make_circle(center, r, 0.3, 2 * kPi);
      ASSERT_TRUE(circle);
      auto traj = Trajectory::plan(model, c.motion, *circle);
      ASSERT_TRUE(traj) << traj.error().message;
      EXPECT_LE(executed_deviation_mm(model, *traj, circle_distance(center, r)), c.motion.deviation_tolerance_mm)
          << "r = " << r;
      expect_within_limits(model, c.motion, *traj);
      expect_segments_consistent(model, c.motion, *traj);
      EXPECT_EQ(traj->end_steps(), traj->start_steps()) << "a full circle ends where it started";
    }
  }
}

TEST(Trajectory, CircleCentripetalAccelerationCounts) {
  Config c = default_config();
  c.motion.max_speed_mm_s = 400;  // the circle, not the speed limit, must limit the speed
  c.motion.max_cable_speed_mm_s = 400;
  const RobotModel model = model_of(c);
  auto circle = make_circle(Vec(470, 450), 40.0, 0, -4 * kPi);
  ASSERT_TRUE(circle);
  auto traj = Trajectory::plan(model, c.motion, *circle);
  ASSERT_TRUE(traj) << traj.error().message;
  expect_within_limits(model, c.motion, *traj);
  const double v_cruise = traj->profile().front().v_peak_mm_s;
  EXPECT_LT(v_cruise * v_cruise / 40.0, c.motion.max_accel_mm_s2);
  EXPECT_GT(v_cruise, 50.0);
  EXPECT_LE(executed_deviation_mm(model, *traj, circle_distance(Vec(470, 450), 40.0)), c.motion.deviation_tolerance_mm);
}

TEST(Trajectory, SquareStopsAtCornersAndStaysOnEdges) {
  for (const Config& c : configs_to_test()) {
    const RobotModel model = model_of(c);
    for (double side : {100.0, 600.0}) {
      auto sq = make_square(Vec(470, 450), side);
      ASSERT_TRUE(sq);
      auto traj = Trajectory::plan(model, c.motion, *sq);
      ASSERT_TRUE(traj) << traj.error().message;
      const double h = side / 2;
      const std::vector<Vec> corners{Vec(470 - h, 450 - h), Vec(470 + h, 450 - h), Vec(470 + h, 450 + h),
                                     Vec(470 - h, 450 + h), Vec(470 - h, 450 - h)};
      EXPECT_LE(executed_deviation_mm(model, *traj, polyline_distance(corners)), c.motion.deviation_tolerance_mm);
      // 90 degree corners stop, so the acceleration limit holds everywhere, corners included.
      expect_within_limits(model, c.motion, *traj);
      expect_segments_consistent(model, c.motion, *traj);
      ASSERT_EQ(traj->profile().size(), 4u);
      for (const PieceProfile& p : traj->profile()) EXPECT_EQ(p.v0_mm_s, 0.0);
      for (std::size_t k = 1; k < corners.size() - 1; ++k) {
        const double t = traj->profile()[k].t0_s;
        EXPECT_LT((traj->sample(t).pose_mm - corners[k]).norm(), 1e-9);
        EXPECT_LT(traj->sample(t).velocity_mm_s.norm(), 1e-9);
        // Some segment ends exactly at every corner, so no chord cuts it.
        bool found = false;
        for (const CableSegment& s : traj->segments()) found = found || (s.end_pose_mm - corners[k]).norm() < 1e-9;
        EXPECT_TRUE(found) << "corner " << k;
      }
    }
  }
}

TEST(Trajectory, PolylineCornersPassedAtTheSpeedTheyAllow) {
  Config c = default_config();
  c.motion.max_segment_time_s = 5.0;
  const RobotModel model = model_of(c);
  // A 72-gon (5 degree turns: passed at speed) followed by a sharp turn back (a stop).
  std::vector<Vec> pts;
  const Vec center(470, 450);
  for (int k = 0; k <= 72; ++k) pts.push_back(center + 150.0 * Vec(std::cos(k * kPi / 36), std::sin(k * kPi / 36)));
  pts.push_back(center);
  auto poly = make_polyline(pts);
  ASSERT_TRUE(poly);
  auto traj = Trajectory::plan(model, c.motion, *poly);
  ASSERT_TRUE(traj) << traj.error().message;
  EXPECT_LE(executed_deviation_mm(model, *traj, polyline_distance(pts)), c.motion.deviation_tolerance_mm);
  std::vector<double> corner_times;
  for (const PieceProfile& p : traj->profile()) corner_times.push_back(p.t0_s);
  expect_within_limits(model, c.motion, *traj, corner_times);
  expect_segments_consistent(model, c.motion, *traj);
  const auto& prof = traj->profile();
  // 5 degree corners: speed whose velocity jump 2 v sin(2.5 deg) equals the allowed jump.
  const double v_corner = c.motion.corner_speed_jump_mm_s / (2 * std::sin(deg_to_rad(2.5)));
  EXPECT_NEAR(prof[36].v0_mm_s, std::min(v_corner, c.motion.max_speed_mm_s), 1e-9);
  EXPECT_GT(prof[36].v0_mm_s, 20.0);
  EXPECT_EQ(prof.back().v0_mm_s, 0.0) << "the sharp turn back to the centre is a stop";
  // Measured velocity jump at every corner within the allowed jump (plus what acceleration adds
  // over the two finite-difference steps).
  const double dt = 1e-4;
  for (std::size_t i = 1; i < prof.size(); ++i) {
    const double t = prof[i].t0_s;
    const Vec v_before = (traj->sample(t).pose_mm - traj->sample(t - dt).pose_mm) / dt;
    const Vec v_after = (traj->sample(t + dt).pose_mm - traj->sample(t).pose_mm) / dt;
    EXPECT_LE((v_after - v_before).norm(), c.motion.corner_speed_jump_mm_s + 2 * c.motion.max_accel_mm_s2 * dt + 1e-6)
        << "corner " << i;
  }
}

TEST(Trajectory, CableSpeedLimitIsHonoured) {
  Config c = default_config();
  c.motion.max_cable_speed_mm_s = 30;
  const RobotModel model = model_of(c);
  auto traj = Trajectory::plan(model, c.motion, make_line(Vec(100, 450), Vec(840, 450)));
  ASSERT_TRUE(traj) << traj.error().message;
  expect_within_limits(model, c.motion, *traj);
  expect_segments_consistent(model, c.motion, *traj);
}

TEST(Trajectory, TighterToleranceGivesMoreSegmentsAndHolds) {
  Config c = default_config();
  c.motion.max_segment_time_s = 10;  // only the deviation decides the segment length
  const RobotModel model = model_of(c);
  const Vec a(120, 120), b(820, 780);
  auto loose = Trajectory::plan(model, c.motion, make_line(a, b));
  c.motion.deviation_tolerance_mm = 0.01;
  auto tight = Trajectory::plan(model, c.motion, make_line(a, b));
  ASSERT_TRUE(loose && tight);
  EXPECT_GT(tight->segments().size(), loose->segments().size());
  EXPECT_LE(executed_deviation_mm(model, *tight, polyline_distance({a, b})), 0.01);
  // Cable-space chords are not straight on the plane: a single chord would be far off.
  const CableLengths la = model.lengths_mm(a), lb = model.lengths_mm(b);
  const PathPiece piece = make_line(a, b).pieces[0];
  EXPECT_GT(trajectory_detail::chord_deviation_mm(model, la, lb, a, piece, 0, piece.length_mm(), 32), 1.0);
}

TEST(Trajectory, ToleranceBelowTheStepGridIsRefused) {
  Config c = default_config();
  c.motion.deviation_tolerance_mm = 0.001;  // below what whole steps (about 0.007 mm) allow
  const RobotModel model = model_of(c);
  auto traj = Trajectory::plan(model, c.motion, make_line(Vec(300, 300), Vec(600, 500)));
  ASSERT_FALSE(traj);
  EXPECT_NE(traj.error().message.find("cannot keep within 0.0010 mm"), std::string::npos) << traj.error().message;
}

TEST(Trajectory, OutsideTheMarginIsRefusedWhole) {
  const Config c = default_config();
  const RobotModel model = model_of(c);
  // Starts well inside (70 mm from the right edge); the top of the circle comes within 50 mm of
  // the upper edge.
  auto circle = make_circle(Vec(470, 450), 400, 0);
  ASSERT_TRUE(circle);
  ASSERT_TRUE(check_pose_feasible(model, circle->start_mm).ok);
  auto traj = Trajectory::plan(model, c.motion, *circle);
  ASSERT_FALSE(traj);
  const std::string& msg = traj.error().message;
  EXPECT_NE(msg.find("the circle leaves the workspace at ("), std::string::npos) << msg;
  EXPECT_NE(msg.find("(piece 1 of 1, arc): there it enters the 60.000 mm margin kept free along the anchor polygon's edge"),
            std::string::npos)
      << msg;
  // The point named is where the arc crosses into the margin, to well below a millimetre.
  const auto at = msg.find(" at (") + 5;
  const Vec named(std::stod(msg.substr(at)), std::stod(msg.substr(msg.find(", ", at) + 2)));
  EXPECT_NEAR(distance_inside_anchor_polygon_mm(model, named), c.robot.workspace_margin_mm, 0.01) << msg;
  // And the same path through with_approach: the refusal names the piece where it happens.
  auto approached = Trajectory::plan(model, c.motion, with_approach(Vec(470, 450), *circle));
  ASSERT_FALSE(approached);
  EXPECT_NE(approached.error().message.find("(piece 2 of 2, arc)"), std::string::npos) << approached.error().message;
  // A target in the margin is refused as the target, with the nearest point it may go to
  // (y = 840 is exactly the margin; the suggestion is a hair inside it).
  auto line = Trajectory::plan(model, c.motion, make_line(Vec(470, 450), Vec(470, 880)));
  ASSERT_FALSE(line);
  EXPECT_EQ(line.error().message,
            "the target (470.000, 880.000) mm is outside the workspace: 20.000 mm from the anchor polygon's edge, in "
            "the 60.000 mm margin kept free along it; the nearest allowed point is (470.000, 839.990) mm");
  // Far outside: how far, without two equal numbers that read as a contradiction.
  auto far = Trajectory::plan(model, c.motion, make_line(Vec(470, 450), Vec(470, 5000)));
  ASSERT_FALSE(far);
  EXPECT_NE(far.error().message.find("(470.000, 5000.000) mm is outside the workspace: beyond the anchor polygon's edge by "
                                     "4100.000 mm (the workspace ends 60.000 mm inside it); the nearest allowed point is "
                                     "(470.000, 839.990) mm"),
            std::string::npos)
      << far.error().message;
}

TEST(Workspace, TheNearestFeasiblePoseIsNearerThanAnyOtherFeasiblePose) {
  const Config c = default_config();
  const RobotModel model = model_of(c);
  for (const Vec& target : {Vec(5000, 5000), Vec(-300, 450), Vec(470, 880), Vec(30, 20), Vec(900, -800)}) {
    const auto near = nearest_feasible_pose(model, target);
    ASSERT_TRUE(near) << target.transpose();
    EXPECT_TRUE(check_pose_feasible(model, *near).ok) << near->transpose();
    // Typed back in as the message prints it (3 decimals), it is allowed too.
    const Vec printed((*near * 1000).array().round() / 1000);
    EXPECT_TRUE(check_pose_feasible(model, printed).ok) << printed.transpose();
    // No feasible pose of a 5 mm grid over the frame is nearer by more than the half millimetre
    // the search promises where tensions and cable lengths limit the region.
    double best = 1e18;
    for (double x = -100; x <= 1100; x += 5) {
      for (double y = -100; y <= 1100; y += 5) {
        if (check_pose_geometry(model, Vec(x, y)).ok && check_pose_feasible(model, Vec(x, y)).ok) {
          best = std::min(best, (Vec(x, y) - target).norm());
        }
      }
    }
    EXPECT_LE((*near - target).norm(), best + 0.5) << target.transpose();
  }
  const Vec inside(470, 450);
  EXPECT_EQ(nearest_feasible_pose(model, inside), std::optional<Vec>(inside));
}

TEST(Trajectory, TensionInfeasibleRegionIsRefusedWhole) {
  Config c = default_config();
  // Near the top edge the upper cables are nearly horizontal and need a large tension to hold
  // the platform's weight. A V through the top middle, with the tension limit just below what the
  // apex needs: both ends (lower down) are feasible, the apex region is not.
  const Vec a(150, 350), apex(470, 70), b(790, 350);
  auto feasible_with = [&](double tension_max_N, const Vec& p) {
    Config t = c;
    t.robot.tension_max_N = tension_max_N;
    return check_pose_feasible(model_of(t), p).ok;
  };
  double lo = c.robot.tension_min_N * 1.01, hi = c.robot.tension_max_N;
  ASSERT_TRUE(feasible_with(hi, apex));
  ASSERT_FALSE(feasible_with(lo, apex));
  for (int k = 0; k < 40; ++k) (feasible_with(0.5 * (lo + hi), apex) ? hi : lo) = 0.5 * (lo + hi);
  c.robot.tension_max_N = 0.9 * hi;
  const RobotModel model = model_of(c);
  ASSERT_TRUE(check_pose_feasible(model, a).ok);
  ASSERT_TRUE(check_pose_feasible(model, b).ok);
  ASSERT_TRUE(check_pose_geometry(model, apex).ok);
  ASSERT_FALSE(check_pose_feasible(model, apex).ok);
  auto poly = make_polyline({a, apex, b});
  ASSERT_TRUE(poly);
  auto traj = Trajectory::plan(model, c.motion, *poly);
  ASSERT_FALSE(traj);
  const std::string& msg = traj.error().message;
  EXPECT_NE(msg.find("the polyline leaves the workspace at ("), std::string::npos) << msg;
  EXPECT_NE(msg.find("(piece 1 of 2, line): ("), std::string::npos) << msg;
  EXPECT_NE(msg.find("cannot be held: "), std::string::npos) << msg;
  // The first infeasible point is between the start and the apex.
  const double at_mm = std::stod(msg.substr(msg.find(" mm, ") + 5));
  EXPECT_GT(at_mm, 0.0);
  EXPECT_LT(at_mm, (apex - a).norm());
}

TEST(Trajectory, SamplerFollowsThePlan) {
  const Config c = default_config();
  const RobotModel model = model_of(c);
  auto circle = make_circle(Vec(470, 450), 100, 0);
  ASSERT_TRUE(circle);
  auto traj = Trajectory::plan(model, c.motion, with_approach(Vec(470, 450), *circle));
  ASSERT_TRUE(traj) << traj.error().message;
  EXPECT_TRUE(traj->sample(-1).pose_mm.isApprox(Vec(470, 450)));
  EXPECT_FALSE(traj->sample(0).done);
  const TrajectorySample end = traj->sample(traj->duration_s() + 1);
  EXPECT_TRUE(end.done);
  EXPECT_LT((end.pose_mm - Vec(570, 450)).norm(), 1e-9);
  EXPECT_EQ(end.velocity_mm_s.norm(), 0.0);
  EXPECT_TRUE(traj->sample(std::nan("")).done);
  // Velocity and acceleration of the sampler agree with finite differences of its poses.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> when(0.01, traj->duration_s() - 0.01);
  for (int k = 0; k < 200; ++k) {
    const double t = when(rng);
    const double dt = 1e-5;
    const TrajectorySample s = traj->sample(t);
    const Vec fd_v = (traj->sample(t + dt).pose_mm - traj->sample(t - dt).pose_mm) / (2 * dt);
    EXPECT_LT((fd_v - s.velocity_mm_s).norm(), 0.02) << "t = " << t;
    EXPECT_LE(s.velocity_mm_s.norm(), c.motion.max_speed_mm_s + 1e-9);
    EXPECT_LE(s.accel_mm_s2.norm(), c.motion.max_accel_mm_s2 * (1 + 1e-9));
    EXPECT_LE(circle_distance(Vec(470, 450), 100)(s.pose_mm) * (s.s_mm > 100.0 ? 1.0 : 0.0), 1e-9);
  }
  // Segment lookup: the segment being executed at t.
  const auto& segs = traj->segments();
  EXPECT_EQ(traj->segment_index_at(0), 0u);
  EXPECT_EQ(traj->segment_index_at(traj->duration_s() + 1), segs.size());
  for (std::size_t i = 0; i < segs.size(); i += 7) {
    EXPECT_EQ(traj->segment_index_at(segs[i].end_time_s - 1e-9), i);
    EXPECT_LT((traj->sample(segs[i].end_time_s).pose_mm - segs[i].end_pose_mm).norm(), 1e-6);
  }
}

TEST(Trajectory, ZeroLengthMoveHasNoSegments) {
  const Config c = default_config();
  const RobotModel model = model_of(c);
  auto traj = Trajectory::plan(model, c.motion, make_line(Vec(400, 400), Vec(400, 400)));
  ASSERT_TRUE(traj) << traj.error().message;
  EXPECT_TRUE(traj->segments().empty());
  EXPECT_EQ(traj->duration_s(), 0.0);
  EXPECT_TRUE(traj->sample(0).done);
  EXPECT_EQ(traj->end_steps(), model.steps_for_pose(Vec(400, 400)));
  // Staying at an infeasible pose is refused too.
  EXPECT_FALSE(Trajectory::plan(model, c.motion, make_line(Vec(10, 10), Vec(10, 10))));
}

TEST(Trajectory, PulleyModelAndPlatformOffsetsToo) {
  Config c = default_config();
  c.robot.pulley_radius_mm = 25;
  c.robot.platform_offsets_mm = {Vec(-50, -50), Vec(50, -50), Vec(50, 50), Vec(-50, 50)};
  c.motion.max_segment_time_s = 5.0;
  const RobotModel model = model_of(c);
  auto circle = make_circle(Vec(470, 450), 150, 1.0);
  ASSERT_TRUE(circle);
  auto traj = Trajectory::plan(model, c.motion, *circle);
  ASSERT_TRUE(traj) << traj.error().message;
  EXPECT_LE(executed_deviation_mm(model, *traj, circle_distance(Vec(470, 450), 150)), c.motion.deviation_tolerance_mm);
  expect_within_limits(model, c.motion, *traj);
  expect_segments_consistent(model, c.motion, *traj);
}

TEST(Trajectory, MicroscopicApproachFromTheMeasuredPose) {
  // The board's position seen through FK is never exactly a shape's start.
  const Config c = default_config();
  const RobotModel model = model_of(c);
  auto sq = make_square(Vec(470, 450), 100);
  ASSERT_TRUE(sq);
  for (double off_mm : {1e-6, 2e-3, 0.5}) {
    const Path p = with_approach(sq->start_mm + Vec(off_mm, -off_mm), *sq);
    auto traj = Trajectory::plan(model, c.motion, p);
    ASSERT_TRUE(traj) << traj.error().message;
    const std::vector<Vec> corners{p.start_mm,    Vec(420, 400), Vec(520, 400),
                                   Vec(520, 500), Vec(420, 500), Vec(420, 400)};
    EXPECT_LE(executed_deviation_mm(model, *traj, polyline_distance(corners)), c.motion.deviation_tolerance_mm);
    expect_within_limits(model, c.motion, *traj);
    expect_segments_consistent(model, c.motion, *traj);
  }
}

TEST(Trajectory, RandomMovesLandOnTheirTargets) {
  const Config c = default_config();
  const RobotModel model = model_of(c);
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> x(80, 860), y(80, 820);
  for (int k = 0; k < 20; ++k) {
    const Vec a(x(rng), y(rng)), b(x(rng), y(rng));
    auto traj = Trajectory::plan(model, c.motion, make_line(a, b));
    ASSERT_TRUE(traj) << traj.error().message;
    EXPECT_EQ(traj->end_steps(), model.steps_for_pose(b));
    for (const CableSegment& s : traj->segments()) EXPECT_LE(s.deviation_mm, c.motion.deviation_tolerance_mm);
  }
}

}  // namespace
}  // namespace cdpr::control
