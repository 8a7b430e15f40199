// The drift monitor against a simulated robot over simulated hours: the true geometry changes
// the way a real robot's does (a cable creeping, a drum slipping, a cable wound onto another
// layer, an anchor moving, the camera bumped), the camera measures the pose with noise, and the
// monitor must say fine, drifting or jump, name the parameter, and say how fast.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>

#include "cdpr/calib/drift_monitor.hpp"
#include "cdpr/calib/drift_self_calibration.hpp"
#include "cdpr/config/config.hpp"

namespace cdpr::calib {
namespace {

struct Fault {
  std::function<void(double t_s, RobotConfig&, DrivesConfig&)> geometry;  ///< the true robot at t
  std::function<Eigen::Vector2d(double t_s)> camera;                        ///< camera offset at t
};

struct DriftRun {
  std::vector<DriftReport> reports;  ///< one per observation
  std::vector<double> t_s;
};

class DriftScene {
 public:
  explicit DriftScene(unsigned seed) : rng_(seed), cfg_(load_config(CDPR_SOURCE_DIR "/config/default.yaml")) {
    model_ = std::make_unique<RobotModel>(*RobotModel::create(cfg_.robot, cfg_.drives));
    // The calibration left small errors: within what the monitor's prior allows.
    std::normal_distribution<double> n(0.0, 1.0);
    for (int i = 0; i < kCables; ++i) {
      const auto u = static_cast<std::size_t>(i);
      calib_l0_[u] = 0.08 * n(rng_);
      calib_anchor_[u] = Eigen::Vector2d(0.08 * n(rng_), 0.08 * n(rng_));
    }
  }
  const RobotModel& model() const { return *model_; }
  double noise_mm = 0.02;  ///< the camera's 1-sigma per axis (the observations say 0.02)

  /// Observations at `rate_hz` at random poses over `duration_s` of simulated time.
  DriftRun run(const DriftMonitorOptions& o, const Fault& fault, double duration_s, double rate_hz = 2.0,
          const std::function<Eigen::Vector2d(int)>& extra_error = nullptr, DriftMonitor* given = nullptr) {
    auto created = DriftMonitor::create(*model_, o);
    EXPECT_TRUE(created.has_value()) << (created ? "" : created.error().message);
    DriftMonitor* mon = given ? given : &*created;
    DriftRun out;
    std::uniform_real_distribution<double> ux(280, 660), uy(260, 640);
    std::normal_distribution<double> noise(0.0, noise_mm);
    const int n = static_cast<int>(duration_s * rate_hz);
    for (int k = 0; k < n; ++k) {
      const double t = k / rate_hz;
      const RobotModel truth = true_model(fault, t);
      const MotorSteps steps = model_->steps_for_pose(Eigen::Vector2d(ux(rng_), uy(rng_)));
      DriftObservation obs;
      obs.t_s = t;
      obs.steps = steps;
      obs.measured_mm = truth.forward(truth.lengths_for_steps(steps)).pose_mm + Eigen::Vector2d(noise(rng_), noise(rng_));
      if (fault.camera) obs.measured_mm += fault.camera(t);
      if (extra_error) obs.measured_mm += extra_error(k);
      out.reports.push_back(mon->update(obs));
      out.t_s.push_back(t);
    }
    return out;
  }

  /// The true robot at `t_s` under `fault`.
  RobotModel true_model(const Fault& fault, double t_s) const {
    RobotConfig robot = model_->robot();
    DrivesConfig drives = model_->drives();
    std::array<double, kCables> l0{};
    for (int i = 0; i < kCables; ++i) {
      const auto u = static_cast<std::size_t>(i);
      l0[u] = model_->length_at_zero_steps_mm()[i] + calib_l0_[u];
      robot.anchors_mm[u] += calib_anchor_[u];
    }
    drives.length_at_zero_steps_mm = l0;
    if (fault.geometry) fault.geometry(t_s, robot, drives);
    return *RobotModel::create(robot, drives);
  }

 private:
  std::mt19937 rng_;
  Config cfg_;
  std::unique_ptr<RobotModel> model_;
  std::array<double, kCables> calib_l0_{};
  std::array<Eigen::Vector2d, kCables> calib_anchor_{};
};

/// First time after `from_s` the verdict is `v` (negative: never).
double first_time(const DriftRun& r, DriftVerdict v, double from_s) {
  for (std::size_t k = 0; k < r.reports.size(); ++k) {
    if (r.t_s[k] >= from_s && r.reports[k].verdict == v) return r.t_s[k];
  }
  return -1;
}

int count_not_fine(const DriftRun& r) {
  int n = 0;
  for (const DriftReport& d : r.reports) n += d.verdict != DriftVerdict::fine;
  return n;
}

bool names(const DriftReport& r, const std::string& name, std::size_t within_first = 2) {
  for (std::size_t i = 0; i < std::min(within_first, r.named.size()); ++i) {
    if (r.named[i].name == name) return true;
  }
  return false;
}

std::string dump(const DriftReport& r) { return r.message + " (cusum " + std::to_string(r.cusum) + ")"; }

constexpr double kFaultAtS = 600;

// Ten hours of normal work, one observation a second, camera noise 0.03 mm (the observations
// claim 0.02).
TEST(DriftMonitor, AnUnchangedRobotStaysFineForHours) {
  for (unsigned seed : {1u, 2u, 3u}) {
    DriftScene scene(seed);
    scene.noise_mm = 0.03;
    const DriftRun r = scene.run({}, {}, 10 * 3600.0, 1.0);
    EXPECT_EQ(count_not_fine(r), 0) << "seed " << seed << ": " << dump(r.reports.back());
  }
}

// A cable creeps from the moment it was calibrated on: 1 mm over 20 minutes on cable 2.
TEST(DriftMonitor, CableCreepIsDriftingWithItsRate) {
  DriftScene scene(4);
  Fault creep;
  creep.geometry = [](double t, RobotConfig&, DrivesConfig& d) { (*d.length_at_zero_steps_mm)[1] += t / 1200.0; };
  const DriftRun r = scene.run({}, creep, 1200.0);
  const double found = first_time(r, DriftVerdict::drifting, 0);
  ASSERT_GT(found, 0) << dump(r.reports.back());
  const DriftReport& end = r.reports.back();
  std::printf("[ measured ] creep 3 mm/h: drifting after %.0f s (%.2f mm crept); after 20 min: %s\n", found,
              found / 1200.0, end.message.c_str());
  EXPECT_LT(found, 600.0);
  EXPECT_EQ(first_time(r, DriftVerdict::jump, 0), -1) << "a slow creep is no jump";
  EXPECT_EQ(end.verdict, DriftVerdict::drifting) << dump(end);
  ASSERT_FALSE(end.named.empty());
  EXPECT_EQ(end.named[0].name, "length_at_zero_steps_mm[1]") << dump(end);
  EXPECT_NEAR(end.named[0].rate_per_h.x(), 3.0, 0.6) << dump(end);
  // Its change since the reference, taken once the estimate settled (100 s in).
  EXPECT_NEAR(end.named[0].change.x(), 1.0 - 100.0 / 1200.0, 0.15) << dump(end);
}

struct JumpCase {
  const char* what;
  Fault fault;
  const char* parameter;
  Eigen::Vector2d change;
  double tolerance;
};

TEST(DriftMonitor, SuddenChangesAreJumpsNamingTheParameter) {
  const auto after = [](double t) { return t >= kFaultAtS; };
  std::vector<JumpCase> cases;
  cases.push_back({"drum slip 0.5 mm", {[after](double t, RobotConfig&, DrivesConfig& d) {
                     if (after(t)) (*d.length_at_zero_steps_mm)[2] += 0.5;
                   }, nullptr}, "length_at_zero_steps_mm[2]", {0.5, 0}, 0.15});
  cases.push_back({"drum 0.3 % (another layer)", {[after](double t, RobotConfig&, DrivesConfig& d) {
                     if (after(t)) (*d.effective_diameter_mm)[0] *= 1.003;
                   }, nullptr}, "effective_diameter_mm[0]", {0.3, 0}, 0.08});
  cases.push_back({"anchor 4 moved 1 mm", {[after](double t, RobotConfig& r, DrivesConfig&) {
                     if (after(t)) r.anchors_mm[3].x() += 1.0;
                   }, nullptr}, "anchors_mm[3]", {1.0, 0}, 0.3});
  // 3 px at the default camera's scale (about 1.75 px/mm at 1 m): 1.7 mm.
  cases.push_back({"camera bumped 3 px", {nullptr, [after](double t) {
                     return after(t) ? Eigen::Vector2d(1.2, -1.2) : Eigen::Vector2d(0, 0);
                   }}, "camera_mm", {1.2, -1.2}, 0.3});
  unsigned seed = 10;
  for (const JumpCase& c : cases) {
    DriftScene scene(seed++);
    const DriftRun r = scene.run({}, c.fault, kFaultAtS + 300.0);
    EXPECT_EQ(first_time(r, DriftVerdict::jump, 0) >= kFaultAtS || first_time(r, DriftVerdict::jump, 0) < 0, true)
        << c.what << ": no jump before the fault";
    const double found = first_time(r, DriftVerdict::jump, kFaultAtS);
    ASSERT_GT(found, 0) << c.what << ": " << dump(r.reports.back());
    const DriftReport& end = r.reports.back();
    std::printf("[ measured ] %s: jump after %.1f s; 5 min later: %s\n", c.what, found - kFaultAtS, end.message.c_str());
    EXPECT_LT(found - kFaultAtS, 30.0) << c.what;
    EXPECT_EQ(end.verdict, DriftVerdict::jump) << c.what << ": the model still does not fit";
    ASSERT_TRUE(names(end, c.parameter)) << c.what << ": " << dump(end);
    for (const DriftParameter& d : end.named) {
      if (d.name == c.parameter) {
        EXPECT_LT((d.change - c.change).norm(), c.tolerance) << c.what << ": " << d.change.transpose();
      }
    }
  }
}

// A calibration file loaded after a power-up elsewhere: the zero lengths are millimetres off
// from the start (homing hides it behind its correction). That is the reference, not a change.
TEST(DriftMonitor, AStaticModelErrorFromTheStartIsTheReferenceNotAJump) {
  DriftScene scene(40);
  Fault other_power_up;
  other_power_up.geometry = [](double, RobotConfig&, DrivesConfig& d) {
    const double off[4] = {3.0, -2.0, 2.5, -3.0};
    for (int i = 0; i < 4; ++i) (*d.length_at_zero_steps_mm)[static_cast<std::size_t>(i)] += off[i];
  };
  const DriftRun r = scene.run({}, other_power_up, 1800.0);
  EXPECT_EQ(count_not_fine(r), 0) << dump(r.reports.back());
}

// At power-up the board's steps are whatever the last session left, with lengths the model does
// not find consistent: two cables slack, the platform hanging on the other two, a millimetre
// from the model's least-squares pose. Those rests are not observations of the model (taking
// them as the reference once made every commanded pose after them a "jump").
TEST(DriftMonitor, RestsWithSlackCablesAreNotObservations) {
  DriftScene scene(50);
  auto mon = DriftMonitor::create(scene.model());
  ASSERT_TRUE(mon.has_value());
  const RobotModel& m = scene.model();
  MotorSteps slack = m.steps_for_pose(m.home_mm());
  for (int i : {1, 3}) slack[static_cast<std::size_t>(i)] += static_cast<std::int64_t>(1.5 * m.steps_per_mm(i));
  const Eigen::Vector2d hanging = m.forward(m.lengths_for_steps(slack)).pose_mm + Eigen::Vector2d(-1.0, 1.0);
  for (int k = 0; k < 600; ++k) {
    DriftObservation obs;
    obs.t_s = -300.0 + 0.5 * k;
    obs.steps = slack;
    obs.measured_mm = hanging;
    EXPECT_EQ(mon->update(obs).verdict, DriftVerdict::fine);
  }
  EXPECT_EQ(mon->report().skipped_inconsistent, 600);
  EXPECT_EQ(mon->report().observations, 0);
  const DriftRun r = scene.run({}, {}, 1800.0, 2.0, nullptr, &*mon);
  EXPECT_EQ(count_not_fine(r), 0) << dump(r.reports.back());
  EXPECT_EQ(r.reports.back().skipped_inconsistent, 600) << "commanded poses are all used";
}

TEST(DriftMonitor, AFewBadFramesAreNoJump) {
  DriftScene scene(20);
  // Three isolated 2 mm outliers (a misdetection), far apart.
  const auto outliers = [](int k) {
    return (k == 900 || k == 1500 || k == 2100) ? Eigen::Vector2d(2.0, -1.5) : Eigen::Vector2d(0, 0);
  };
  const DriftRun r = scene.run({}, {}, 1800.0, 2.0, outliers);
  EXPECT_EQ(count_not_fine(r), 0) << dump(r.reports.back());
}

TEST(DriftMonitor, ResetAfterARecalibrationIsFineAgain) {
  DriftScene scene(30);
  auto mon = DriftMonitor::create(scene.model());
  ASSERT_TRUE(mon.has_value());
  Fault bump;
  bump.camera = [](double t) { return t >= kFaultAtS ? Eigen::Vector2d(2, 0) : Eigen::Vector2d(0, 0); };
  (void)scene.run({}, bump, kFaultAtS + 60.0, 2.0, nullptr, &*mon);
  EXPECT_EQ(mon->report().verdict, DriftVerdict::jump) << dump(mon->report());
  mon->reset();
  EXPECT_EQ(mon->report().verdict, DriftVerdict::fine);
  EXPECT_EQ(mon->estimate().norm(), 0.0);
}

struct LandingError {
  double rms_mm = 0;
  double max_mm = 0;
};

// Where the robot lands when `model` commands 30 poses the monitor never observed (a wider area
// than its observations, another random stream), against the true robot.
LandingError landing_error(const RobotModel& model, const RobotModel& truth) {
  std::mt19937 rng(777);
  std::uniform_real_distribution<double> ux(200, 740), uy(180, 720);
  LandingError out;
  for (int k = 0; k < 30; ++k) {
    const Eigen::Vector2d target(ux(rng), uy(rng));
    const MotorSteps steps = model.steps_for_pose(target);
    const double e = (truth.forward(truth.lengths_for_steps(steps), target).pose_mm - target).norm();
    out.rms_mm += e * e / 30.0;
    out.max_mm = std::max(out.max_mm, e);
  }
  out.rms_mm = std::sqrt(out.rms_mm);
  return out;
}

// The self-calibration the monitor proposes brings the landing error at 30 unvisited poses back
// to within 1.5x of what it was right after the calibration.
TEST(DriftSelfCalibration, BringsTheLandingErrorBackAfterEachRobotFault) {
  const auto after = [](double t) { return t >= kFaultAtS; };
  std::vector<std::pair<const char*, Fault>> faults;
  faults.push_back({"cable creep 1 mm / 20 min", {[](double t, RobotConfig&, DrivesConfig& d) {
                      (*d.length_at_zero_steps_mm)[1] += t / 1200.0;
                    }, nullptr}});
  faults.push_back({"drum slip 0.5 mm", {[after](double t, RobotConfig&, DrivesConfig& d) {
                      if (after(t)) (*d.length_at_zero_steps_mm)[2] += 0.5;
                    }, nullptr}});
  faults.push_back({"drum 0.3 %", {[after](double t, RobotConfig&, DrivesConfig& d) {
                      if (after(t)) (*d.effective_diameter_mm)[0] *= 1.003;
                    }, nullptr}});
  faults.push_back({"anchor 1 mm", {[after](double t, RobotConfig& r, DrivesConfig&) {
                      if (after(t)) r.anchors_mm[3].x() += 1.0;
                    }, nullptr}});
  unsigned seed = 60;
  std::printf("[ measured ] landing error at 30 unvisited poses, RMS / max mm (true):\n");
  std::printf("[ measured ] | fault | after calibration | after the fault | after self-calibration | change |\n");
  for (const auto& [what, fault] : faults) {
    DriftScene scene(seed++);
    auto mon = DriftMonitor::create(scene.model());
    ASSERT_TRUE(mon.has_value());
    const double end_s = 1200.0;
    (void)scene.run({}, fault, end_s, 2.0, nullptr, &*mon);
    const LandingError calibrated = landing_error(scene.model(), scene.true_model(fault, 0));
    const RobotModel truth_now = scene.true_model(fault, end_s);
    const LandingError faulted = landing_error(scene.model(), truth_now);
    const SelfCalibration sc = self_calibration(*mon);
    ASSERT_TRUE(sc.usable) << what << ": " << sc.message << " / " << dump(mon->report());
    const LandingError corrected = landing_error(*sc.model, truth_now);
    std::printf("[ measured ] | %s | %.3f / %.3f | %.3f / %.3f | %.3f / %.3f | %s |\n", what, calibrated.rms_mm,
                calibrated.max_mm, faulted.rms_mm, faulted.max_mm, corrected.rms_mm, corrected.max_mm, sc.message.c_str());
    EXPECT_GT(faulted.rms_mm, 1.5 * calibrated.rms_mm) << what << ": the fault must matter for the test to mean anything";
    EXPECT_LE(corrected.rms_mm, 1.5 * calibrated.rms_mm) << what;
    EXPECT_LE(corrected.max_mm, 1.5 * calibrated.max_mm) << what;
  }
}

TEST(DriftSelfCalibration, ACameraBumpIsNotCorrectedInTheModel) {
  DriftScene scene(70);
  auto mon = DriftMonitor::create(scene.model());
  ASSERT_TRUE(mon.has_value());
  Fault bump;
  bump.camera = [](double t) { return t >= kFaultAtS ? Eigen::Vector2d(1.2, -1.2) : Eigen::Vector2d(0, 0); };
  (void)scene.run({}, bump, kFaultAtS + 300.0, 2.0, nullptr, &*mon);
  const SelfCalibration sc = self_calibration(*mon);
  EXPECT_FALSE(sc.usable);
  EXPECT_FALSE(sc.model.has_value());
  EXPECT_NE(sc.message.find("camera"), std::string::npos) << sc.message;
}

TEST(DriftSelfCalibration, NothingToCorrectWhileFine) {
  DriftScene scene(71);
  auto mon = DriftMonitor::create(scene.model());
  ASSERT_TRUE(mon.has_value());
  (void)scene.run({}, {}, 600.0, 2.0, nullptr, &*mon);
  const SelfCalibration sc = self_calibration(*mon);
  EXPECT_FALSE(sc.usable);
  EXPECT_NE(sc.message.find("no change"), std::string::npos) << sc.message;
}

}  // namespace
}  // namespace cdpr::calib
