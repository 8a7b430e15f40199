// The daemon with `capture.source: v4l2` on the emulated camera (real clock, in process: the
// system-call seam is this test binary's): every frame is rendered by sim/SimCamera at the pose
// the robot holds on the simulated board; the pipeline finds the effector in them, and an
// unplug mid-run is reported on CDPR_HEALTH and survived (reopened once the camera is back).
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cdpr/health_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <functional>
#include <thread>

#include "support/closed_loop_turn.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/control/path_error.hpp"
#include "cdpr/io/command_client.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/daemon.hpp"
#include "cdpr/sim/grbl_sim.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

// What the daemon publishes, as a viewer sees it (handled on the test's thread while waiting).
struct Listener {
  explicit Listener(const std::string& url) {
    auto b = io::open_lcm_bus(url);
    if (!b) return;
    bus = std::move(*b);
    (void)bus->subscribe("CDPR_HEALTH", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::health_t>(d)) health = *m, ++healths;
    });
    (void)bus->subscribe("CDPR_LANDMARKS", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::landmarks_t>(d); m && m->effector_valid) last = *m, ++found;
    });
  }
  bool wait_for(const std::function<bool()>& done, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      if (done()) return true;
      (void)bus->handle(0.02);
    }
    return done();
  }
  std::unique_ptr<io::Bus> bus;
  cdpr::health_t health{};
  cdpr::landmarks_t last{};
  int healths = 0, found = 0;
};

TEST(UvcDaemon, MeasuresTheRobotOnTheEmulatedCameraAndSurvivesAnUnplug) {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.capture.source = "v4l2";
  cfg.capture.device = fake_uvc::Config{}.path;
  cfg.capture.reopen_initial_s = 0.2;
  auto robot = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  ASSERT_TRUE(robot);
  auto scene = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(scene) << scene.error().message;
  const Eigen::Vector2d home = robot->truth().home_mm();
  fake_uvc::Config fc;
  fc.virtual_clock = false;  // the daemon's threads wait in real time
  // Every frame rendered by the simulator's camera (its own sensor noise each time), at the pose
  // the robot holds: at rest where it powered up, home.
  std::atomic<int> rendered{0};
  fc.frames = [cam = scene->get(), home, jpeg = std::vector<std::uint8_t>(), &rendered](
                  const fake_uvc::FrameRequest& r, std::span<std::uint8_t> out) mutable -> std::size_t {
    if (r.fourcc != V4L2_PIX_FMT_MJPEG || r.width_px != 1920 || !cam->render_jpeg(home, jpeg)) return 0;
    ++rendered;
    const std::size_t n = std::min(out.size(), jpeg.size());
    std::memcpy(out.data(), jpeg.data(), n);
    return n;
  };
  fake_uvc::FakeUvc cam(fc);

  // A port of its own: the integration tests use 7800 + pid % 1000.
  const std::string url = "udpm://239.255.76.67:" + std::to_string(8800 + getpid() % 1000) + "?ttl=0";
  Listener lcm(url);
  ASSERT_TRUE(lcm.bus);
  auto d = runtime::Daemon::create(cfg, {.lcm_url = url});
  ASSERT_TRUE(d) << d.error().message;
  ASSERT_TRUE((*d)->start());
  runtime::Daemon& daemon = **d;
  ASSERT_TRUE(lcm.wait_for([&] { return lcm.found >= 10 && lcm.healths >= 1; }, 20)) << daemon.status_line();
  EXPECT_EQ(lcm.health.camera_status, "ok");
  // The driver's timestamps (CLOCK_MONOTONIC) are what the frame-to-state latency is taken from.
  std::printf("[ measured ] health: %.1f fps captured, latency mean %.3f s max %.3f s\n", lcm.health.frame_rate_hz,
              lcm.health.latency_mean_s, lcm.health.latency_max_s);
  EXPECT_GT(lcm.health.frame_rate_hz, 10.0);  // the camera gives 30
  EXPECT_GT(lcm.health.latency_mean_s, 0.0);
  EXPECT_LT(lcm.health.latency_max_s, 1.0);
  // Measured through the real V4L2 -> MJPEG -> vision path, where the robot truly stands.
  EXPECT_NEAR(lcm.last.effector.x_mm, home.x(), 1.0);
  EXPECT_NEAR(lcm.last.effector.y_mm, home.y(), 1.0);
  std::printf("[ measured ] effector (%.2f, %.2f) mm, true home (%.2f, %.2f) mm\n", lcm.last.effector.x_mm,
              lcm.last.effector.y_mm, home.x(), home.y());

  cam.unplug();
  ASSERT_TRUE(lcm.wait_for([&] { return lcm.health.camera_status.find("reopening") != std::string::npos; }, 5))
      << daemon.status_line();
  EXPECT_NE(daemon.status_line().find("camera reopening"), std::string::npos) << daemon.status_line();
  const int found_unplugged = lcm.found;
  cam.replug();
  ASSERT_TRUE(lcm.wait_for([&] { return lcm.found >= found_unplugged + 10 && lcm.health.camera_status == "ok"; }, 20))
      << daemon.status_line();
  EXPECT_GE(lcm.health.frames_corrupt, 1);  // the unplug's error, counted
  EXPECT_GE(cam.stats().opens, 2u);
  // The reopen is counted in the health message while frames flow again.
  ASSERT_TRUE(lcm.wait_for([&] { return lcm.health.camera_reopens >= 1; }, 5)) << daemon.status_line();
  EXPECT_GE(rendered.load(), 20);
  daemon.shutdown(5.0);
  d->reset();  // the daemon owns the camera until it is destroyed
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

// The robot, its simulated board on a pty (taken by the daemon for a real one: board.port is
// its path) and the emulated camera rendering the robot where that board's steps put it, so
// every correction the daemon makes is seen through V4L2.
Config closed_loop_config() {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.capture.source = "v4l2";
  cfg.capture.device = fake_uvc::Config{}.path;
  cfg.capture.fps = 15;  // the sim camera's rate: rendering 1080p at 30 fps would load a small machine
  cfg.capture.reopen_initial_s = 0.2;
  // Rendering, decoding and detecting share this process with the board's thread: on a loaded
  // build machine that thread can starve for a while; a starved board is not what this tests.
  cfg.board.response_timeout_s = 10;
  return cfg;
}

struct ClosedLoop {
  ClosedLoop() {
    auto model = RobotModel::create(cfg.robot, cfg.drives);
    if (!robot || !model) return;
    sim::GrblSimOptions so = sim::grbl_sim_options(cfg.sim.board, &*model, &cfg.board);
    so.seed = cfg.sim.seed;
    auto b = sim::GrblSim::start(so);
    auto s = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
    if (!b || !s) return;
    board = std::move(*b);
    scene = std::move(*s);
    cfg.board.port = board->port_path();
    fake_uvc::Config fc;
    fc.virtual_clock = false;
    fc.frames = [this, guess = robot->truth().home_mm(), jpeg = std::vector<std::uint8_t>()](
                    const fake_uvc::FrameRequest& req, std::span<std::uint8_t> out) mutable -> std::size_t {
      // The daemon's capture thread: the previous pose is the best first guess for the next.
      const sim::SimSteps axes = board->position_steps();
      MotorSteps steps{};
      for (std::size_t i = 0; i < steps.size(); ++i) {
        steps[i] = axes[kGrblAxisLetters.find(cfg.board.axis_letters[i])];
      }
      guess = robot->pose_for_steps(steps, guess).pose_mm;
      if (req.fourcc != V4L2_PIX_FMT_MJPEG || !scene->render_jpeg(guess, jpeg)) return 0;
      const std::size_t n = std::min(out.size(), jpeg.size());
      std::memcpy(out.data(), jpeg.data(), n);
      return n;
    };
    cam = std::make_unique<fake_uvc::FakeUvc>(fc);
    const std::string url = "udpm://239.255.76.67:" + std::to_string(8800 + (getpid() + 500) % 1000) + "?ttl=0";
    auto dm = runtime::Daemon::create(cfg, {.lcm_url = url});
    auto bs = io::open_lcm_bus(url);
    if (!dm || !bs || !(*dm)->start()) return;
    daemon = std::move(*dm);
    bus = std::move(*bs);
    if (auto c = io::CommandClient::create(*bus)) client = std::move(*c);
  }
  ~ClosedLoop() {
    client.reset();
    if (daemon) daemon->shutdown(10.0);
    daemon.reset();  // before the camera and the board its threads use
  }
  io::CommandReply send(const std::string& name, std::vector<double> args, bool wait_done = true) {
    const io::CommandWaitOptions wait{.ack_timeout_s = 10, .retransmit_s = 0.3, .wait_done = wait_done, .done_timeout_s = 60};
    auto r = client->send({name, std::move(args), ""}, wait);
    return r ? *r : io::CommandReply{};
  }

  Config cfg = closed_loop_config();
  Result<sim::SimRobot> robot = sim::SimRobot::create(cfg.robot, cfg.drives, cfg.sim);
  std::unique_ptr<sim::GrblSim> board;
  std::unique_ptr<sim::SimCamera> scene;
  std::unique_ptr<fake_uvc::FakeUvc> cam;
  std::unique_ptr<runtime::Daemon> daemon;
  std::unique_ptr<io::Bus> bus;
  std::unique_ptr<io::CommandClient> client;
};

TEST(UvcDaemon, HomesTheRobotSeenThroughTheEmulatedCamera) {
  ClosedLoop loop;
  ASSERT_TRUE(loop.client);
  const io::CommandReply moved = loop.send("goto", {495, 430});
  ASSERT_EQ(moved.outcome, io::CommandOutcome::succeeded) << moved.reason << " " << loop.daemon->status_line();
  const io::CommandReply homed = loop.send("home", {});
  ASSERT_EQ(homed.outcome, io::CommandOutcome::succeeded) << homed.reason << " " << loop.daemon->status_line();
  ASSERT_FALSE(homed.error_mm.empty());
  std::printf("[ measured ] homing through the emulated camera: %zu iterations, first error %.3f mm, last %.3f mm\n",
              homed.error_mm.size(), homed.error_mm.front(), homed.error_mm.back());
  EXPECT_GT(homed.error_mm.front(), 1.0);  // the nominal geometry misses home; the camera corrects it
  EXPECT_LE(homed.error_mm.back(), 0.2);
  EXPECT_GE(loop.cam->stats().frames_sent, 30u);
}

// The closed-loop acceptance run of the simulator (home, calibrate, home, circle, square) with
// every frame going through V4L2 -> MJPEG -> vision, within the same bounds after calibration.
control::PathErrorStats recorded_path_error(ClosedLoop& loop, const std::string& name, std::vector<double> args,
                                            const control::Path& path) {
  std::vector<io::RecordRow> rows;
  const io::CommandWaitOptions wait{.ack_timeout_s = 10, .retransmit_s = 0.3, .wait_done = true, .done_timeout_s = 120};
  auto r = loop.client->send({name, std::move(args), ""}, wait, 0, &rows);
  EXPECT_TRUE(r && r->outcome == io::CommandOutcome::succeeded) << (r ? r->reason : r.error().message);
  std::vector<Eigen::Vector2d> points;
  for (const auto& row : rows) {
    if (row.measured_valid) points.emplace_back(row.x_mm, row.y_mm);
  }
  return control::path_error(path, points);
}

TEST(UvcDaemon, CalibratedCircleAndSquareWithinTheSimulatorBounds) {
  const ClosedLoopTurn turn;  // not alongside the other long closed-loop run
  ClosedLoop loop;
  ASSERT_TRUE(loop.client);
  ASSERT_EQ(loop.send("home", {}).outcome, io::CommandOutcome::succeeded) << loop.daemon->status_line();
  const io::CommandWaitOptions long_wait{.ack_timeout_s = 10, .retransmit_s = 0.3, .wait_done = true, .done_timeout_s = 600};
  auto cal = loop.client->send({"calibrate", {}, ""}, long_wait);
  ASSERT_TRUE(cal && cal->outcome == io::CommandOutcome::succeeded) << (cal ? cal->reason : "") << " " << loop.daemon->status_line();
  ASSERT_EQ(loop.send("goto", {495, 430}).outcome, io::CommandOutcome::succeeded);
  const io::CommandReply home = loop.send("home", {});
  ASSERT_EQ(home.outcome, io::CommandOutcome::succeeded) << home.reason;
  ASSERT_FALSE(home.error_mm.empty());
  EXPECT_LE(home.error_mm.size(), 3u);
  EXPECT_LE(home.error_mm.back(), 0.1);
  ASSERT_EQ(loop.send("goto", {520, 450}).outcome, io::CommandOutcome::succeeded);
  const control::PathErrorStats circle =
      recorded_path_error(loop, "circle", {470, 450, 50}, *control::make_circle({470, 450}, 50));
  ASSERT_EQ(loop.send("goto", {420, 400}).outcome, io::CommandOutcome::succeeded);
  const control::PathErrorStats square =
      recorded_path_error(loop, "square", {470, 450, 100}, *control::make_square({470, 450}, 100));
  std::printf("[ measured ] through V4L2 after calibration (camera-measured): circle RMS %.3f max %.3f mm (%zu frames), "
              "square RMS %.3f max %.3f mm (%zu frames)\n",
              circle.rms_mm, circle.max_mm, circle.count, square.rms_mm, square.max_mm, square.count);
  for (const control::PathErrorStats* e : {&circle, &square}) {
    EXPECT_GT(e->count, 30u);
    EXPECT_LE(e->rms_mm, 0.3);
    EXPECT_LE(e->max_mm, 0.6);
  }
}

bool wait_until(const std::function<bool()>& done, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return done();
}

// What the daemon does today when the camera goes mid-path: the path goes on without it (the
// correction holds), the camera is reopened, and the daemon takes commands again afterwards.
// The camera is unplugged mid-circle for longer than the controller tolerates losing the
// landmarks: the daemon faults and stops, the camera is reopened after the replug, and the robot
// stays stopped until told (clear), then moves again.
TEST(UvcDaemon, AnUnplugMidPathFaultsStopsAndResumesOnlyWhenTold) {
  ClosedLoop loop;
  ASSERT_TRUE(loop.client);
  // A path servoes only when the camera is delivering as it starts: wait for measurements.
  auto frames_measured = [&] {
    const std::string s = loop.daemon->status_line();
    const std::size_t at = s.find(" frames measured");
    const std::size_t from = s.rfind(' ', at - 1);
    return at == std::string::npos || from == std::string::npos ? 0 : std::atoi(s.c_str() + from + 1);
  };
  ASSERT_TRUE(wait_until([&] { return frames_measured() >= 5; }, 10)) << loop.daemon->status_line();
  const io::CommandReply started = loop.send("circle", {470, 450, 50}, false);
  ASSERT_EQ(started.outcome, io::CommandOutcome::accepted) << started.reason;
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  loop.cam->unplug();
  ASSERT_TRUE(wait_until([&] { return loop.daemon->status_line().find("camera reopening") != std::string::npos; }, 5));
  ASSERT_TRUE(wait_until([&] { return loop.daemon->status_line().rfind("fault", 0) == 0; }, 10))
      << loop.daemon->status_line();
  std::printf("[ observed ] camera unplugged mid-circle: %s\n", loop.daemon->status_line().c_str());
  loop.cam->replug();
  ASSERT_TRUE(wait_until([&] { return loop.daemon->status_line().find("camera ok") != std::string::npos; }, 10))
      << loop.daemon->status_line();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(loop.daemon->status_line().rfind("fault", 0), 0u) << "resumed by itself: " << loop.daemon->status_line();
  EXPECT_EQ(loop.send("goto", {470, 450}).outcome, io::CommandOutcome::refused) << "moves only after clear";
  EXPECT_EQ(loop.send("clear", {}).outcome, io::CommandOutcome::succeeded) << loop.daemon->status_line();
  const io::CommandReply back = loop.send("goto", {470, 450});
  EXPECT_EQ(back.outcome, io::CommandOutcome::succeeded) << back.reason << " " << loop.daemon->status_line();
  EXPECT_GE(loop.cam->stats().opens, 2u);
}

}  // namespace
}  // namespace cdpr::test
