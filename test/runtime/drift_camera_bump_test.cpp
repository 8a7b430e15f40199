// A bumped camera, end to end through the renderer: the simulated camera turns by 3 px while the
// robot works (the robot itself unchanged, the model exactly the truth), the detector measures
// every rest on rendered frames, the drift monitor watches. What must happen: a jump, within 5
// measurements of the bump, and no self-calibration of the robot (the robot did not change, so
// correcting its model would make the landing worse).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "cdpr/calib/drift_monitor.hpp"
#include "cdpr/calib/drift_self_calibration.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::runtime {
namespace {

TEST(DriftCameraBump, IsAJumpAndNotARobotSelfCalibration) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  auto sim = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(sim) << sim.error().message;
  const RobotModel& model = sim->truth();  // a perfect calibration: only the camera changes
  auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(cam) << cam.error().message;
  auto det = vision::LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(det) << det.error().message;
  calib::DriftMonitorOptions mo;
  mo.settle_observations = 60;  // fewer renders than the daemon's 200; the same tests after
  auto mon = calib::DriftMonitor::create(model, mo);
  ASSERT_TRUE(mon) << mon.error().message;
  io::MjpegDecoder decoder;
  io::FrameBuffer frame(1920, 1080);
  std::vector<std::uint8_t> jpeg;
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> ux(300, 640), uy(260, 640);
  constexpr int kBefore = 90, kAfter = 12;
  int jump_after = -1;
  for (int k = 0; k < kBefore + kAfter; ++k) {
    if (k == kBefore) {
      ASSERT_TRUE((*cam)->bump(Eigen::Vector2d(3.0, -2.0)));
    }
    const Eigen::Vector2d target(ux(rng), uy(rng));
    const MotorSteps steps = model.steps_for_pose(target);
    const Eigen::Vector2d truth = sim->pose_for_steps(steps, target).pose_mm;
    ASSERT_TRUE((*cam)->render_jpeg(truth, jpeg));
    ASSERT_TRUE(decoder.decode(jpeg, frame));
    const auto& r = det->detect(frame.view());
    ASSERT_TRUE(r.ok && r.has_effector) << r.error;
    calib::DriftObservation obs;
    obs.t_s = 2.0 * k;
    obs.steps = steps;
    obs.measured_mm = Eigen::Vector2d(r.effector.position_mm.x, r.effector.position_mm.y);
    obs.sigma_mm = Eigen::Vector2d(0.03, 0.03);
    const calib::DriftReport& rep = mon->update(obs);
    if (k < kBefore) {
      EXPECT_EQ(rep.verdict, calib::DriftVerdict::fine) << "before the bump, rest " << k << ": " << rep.message;
    } else if (jump_after < 0 && rep.verdict == calib::DriftVerdict::jump) {
      jump_after = k - kBefore + 1;
    }
  }
  const calib::DriftReport& rep = mon->report();
  const calib::SelfCalibration self = calib::self_calibration(*mon);
  std::printf("[ measured ] camera bumped (3, -2) px: jump after %d measurements; report: %s; self-calibration: %s\n",
              jump_after, rep.message.c_str(), self.message.c_str());
  EXPECT_GE(jump_after, 1);
  EXPECT_LE(jump_after, 5);
  EXPECT_FALSE(self.usable) << self.message;
}

}  // namespace
}  // namespace cdpr::runtime
