// The daemon with `capture.source: v4l2` on the emulated camera (real clock, in process: the
// system-call seam is this test binary's): every frame is rendered by sim/SimCamera at the pose
// the robot holds on the simulated board; the pipeline measures them, and an unplug mid-run is
// reported and survived (reopened with back-off once the camera is back).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <cstdio>
#include <functional>
#include <thread>

#include "cdpr/core/config.hpp"
#include "cdpr/runtime/daemon.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

int frames_measured(const std::string& status) {
  const auto at = status.find(", ");
  int n = -1;
  if (at != std::string::npos) std::sscanf(status.c_str() + at + 2, "%d frames measured", &n);
  return n;
}

bool wait_for(const std::function<bool()>& done, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

TEST(UvcDaemon, MeasuresFramesFromTheEmulatedCameraAndSurvivesAnUnplug) {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.capture.source = "v4l2";
  cfg.capture.device = fake_uvc::Config{}.path;
  cfg.capture.reopen_initial_s = 0.2;
  auto robot = SimRobot::create(cfg);
  ASSERT_TRUE(robot);
  auto scene = sim::SimCamera::create(cfg);
  ASSERT_TRUE(scene) << scene.error().message;
  fake_uvc::Config fc;
  fc.virtual_clock = false;  // the daemon's threads wait in real time
  // Every frame rendered by the simulator's camera (its own sensor noise each time), at the pose
  // the robot holds: at rest where it powered up, home.
  std::atomic<int> rendered{0};
  fc.frames = [cam = scene->get(), home = robot->truth().home_mm(), jpeg = std::vector<std::uint8_t>(), &rendered](
                  const fake_uvc::FrameRequest& r, std::span<std::uint8_t> out) mutable -> std::size_t {
    if (r.fourcc != V4L2_PIX_FMT_MJPEG || r.width_px != 1920 || !cam->render_jpeg(home, jpeg)) return 0;
    ++rendered;
    const std::size_t n = std::min(out.size(), jpeg.size());
    std::memcpy(out.data(), jpeg.data(), n);
    return n;
  };
  fake_uvc::FakeUvc cam(fc);

  auto d = runtime::Daemon::create(cfg, {.lcm_url = "memq://"});
  ASSERT_TRUE(d) << d.error().message;
  ASSERT_TRUE((*d)->start());
  runtime::Daemon& daemon = **d;
  ASSERT_TRUE(wait_for([&] { return frames_measured(daemon.status_line()) >= 10; }, 15)) << daemon.status_line();
  EXPECT_NE(daemon.status_line().find("camera ok"), std::string::npos) << daemon.status_line();

  cam.unplug();
  ASSERT_TRUE(wait_for([&] { return daemon.status_line().find("camera reopening") != std::string::npos; }, 5))
      << daemon.status_line();
  const int before = frames_measured(daemon.status_line());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_NE(daemon.status_line().find("No such file or directory"), std::string::npos) << daemon.status_line();
  EXPECT_LE(frames_measured(daemon.status_line()), before + 2);  // nothing new while unplugged

  cam.replug();
  ASSERT_TRUE(wait_for([&] { return frames_measured(daemon.status_line()) >= before + 10; }, 15)) << daemon.status_line();
  EXPECT_NE(daemon.status_line().find("camera ok"), std::string::npos) << daemon.status_line();
  EXPECT_GE(cam.stats().opens, 2u);
  EXPECT_GE(rendered.load(), 20);
  daemon.shutdown(5.0);
  d->reset();  // the daemon owns the camera until it is destroyed
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

}  // namespace
}  // namespace cdpr::test
