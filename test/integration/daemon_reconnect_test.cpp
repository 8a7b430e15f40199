// cdpr-servod and a board that goes away: the simulated board (in this process, on a real pty
// behind a stable symlink, like /dev/serial/by-id/...) is unplugged and plugged back in, at rest
// and mid-path, with and without a power cycle; the daemon is killed with SIGKILL and started
// again on the same board. The daemon faults with the motion stopped, reopens with back-off,
// says in words what came back, adopts the board's position (homed kept only when the board did
// not reset), never moves by itself, and after a restart reports the board's pose and the
// camera's.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cdpr/config/config.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/sim/grbl_sim.hpp"
#include "daemon_client_support.hpp"
#include "daemon_listener.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;

// A board on a stable name and a daemon config for it (recorded frames as the camera, replayed
// once: the camera measures at start-up, then moves run without the visual correction).
struct BoardRig {
  explicit BoardRig(const std::string& name) : dir(testing::TempDir() + "/reconnect_" + name) {
    fs::remove_all(dir);
    fs::create_directories(dir + "/frames");
    for (const char* f : {"clean_00.jpg", "clean_01.jpg", "clean_02.jpg"}) {
      fs::copy_file(std::string(CDPR_SOURCE_DIR "/data/frames/") + f, dir + "/frames/" + f);
    }
    port = dir + "/ttyBOARD";
    config = dir + "/config.yaml";
    std::ofstream(config) << read_text(CDPR_SOURCE_DIR "/data/frames/clean.yaml") << "\nboard:\n  port: " << port
                          << "\n  reopen: {initial_s: 0.2, factor: 2, max_s: 0.8}"
                          << "\ncapture:\n  source: files\n  files:\n    path: " << dir
                          << "/frames\n    rate_hz: 10\n    loop: false\n";
    const Config cfg = load_config(config);
    model.emplace(*RobotModel::create(cfg.robot, cfg.drives));
    sim::GrblSimOptions o = sim::grbl_sim_options(cfg.sim.board, &*model, &cfg.board);
    o.link_path = port;
    auto s = sim::GrblSim::start(o);
    EXPECT_TRUE(s.has_value()) << (s ? "" : s.error().message);
    if (s) board = std::move(*s);
  }
  std::unique_ptr<ChildProcess> start_daemon(const std::string& url, const std::string& log) const {
    return std::make_unique<ChildProcess>(std::vector<std::string>{servod_exe(), "--config", config, "--lcm-url", url},
                                          std::vector<std::string>{}, dir + "/" + log);
  }
  /// The board's true position as the state reports it (steps of the cable axes X Y Z A).
  std::vector<std::int64_t> board_steps() const {
    const sim::SimSteps s = board->position_steps();
    return {s[0], s[1], s[2], s[3]};
  }
  std::string dir, port, config;
  std::optional<RobotModel> model;
  std::unique_ptr<sim::GrblSim> board;
};

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

const cdpr::command_ack_t* done_ack(const Listener& l, std::int64_t id) {
  for (const auto& a : l.acks) {
    if (a.id == id && a.done) return &a;
  }
  return nullptr;
}

struct Case {
  bool mid_path;
  bool power_cycle;
};

class BoardUnplugged : public ::testing::TestWithParam<Case> {};

TEST_P(BoardUnplugged, FaultReopenWithBackoffAdoptAndNeverMoveByItself) {
  const Case c = GetParam();
  BoardRig rig(std::string(c.mid_path ? "mid" : "rest") + (c.power_cycle ? "_reset" : "_kept"));
  ASSERT_NE(rig.board, nullptr);
  const std::string url = test_lcm_url();
  auto daemon = rig.start_daemon(url, "servod.log");
  Listener lcm(url);
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.healths > 0 && has(lcm.health.link_status, "board found: position adopted"); }, 30))
      << lcm.health.link_status << "\n" << daemon->log();
  // Past the recorded frames and the servo's lost timeout: moves run on the model alone.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  std::int64_t interrupted = 0;
  if (c.mid_path) {
    const CtlResult go = ctl(url, "goto 600 560");
    ASSERT_EQ(go.exit_code, 0) << go.err;
    interrupted = go.ack.value("id", std::int64_t{0});
    ASSERT_TRUE(lcm.wait_until([&] { return rig.board->moving(); }, 10));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  } else {
    const CtlResult go = ctl(url, "goto 520 480 --wait");
    ASSERT_EQ(go.exit_code, 0) << go.err;
  }
  rig.board->unplug();
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.state.mode == "fault"; }, 10)) << lcm.state.mode;
  EXPECT_TRUE(lcm.wait_until([&] { return has(lcm.health.link_status, "board lost: ") &&
                                          has(lcm.health.link_status, "; reopening in "); }, 5))
      << lcm.health.link_status;
  if (c.mid_path) {
    // The interrupted command ended, failed, with the reason.
    ASSERT_TRUE(lcm.wait_until([&] { return done_ack(lcm, interrupted) != nullptr; }, 5));
    EXPECT_FALSE(done_ack(lcm, interrupted)->succeeded);
    EXPECT_FALSE(done_ack(lcm, interrupted)->reason.empty());
  }
  // Still gone: clear cannot help, attempts go on with a longer delay each (back-off).
  EXPECT_TRUE(lcm.wait_until([&] { return has(lcm.health.link_status, "last try: "); }, 5)) << lcm.health.link_status;
  EXPECT_EQ(ctl(url, "clear").exit_code, 1);
  EXPECT_TRUE(daemon->running()) << daemon->log();

  ASSERT_TRUE(rig.board->replug(c.power_cycle).has_value());
  const std::string expected = c.power_cycle ? "board back after a reset: not homed" : "board back: position adopted";
  ASSERT_TRUE(lcm.wait_until([&] { return has(lcm.health.link_status, expected); }, 10))
      << lcm.health.link_status << "\n" << daemon->log();
  EXPECT_EQ(lcm.health.link_reconnects, 1);
  EXPECT_TRUE(has(daemon->log(), expected)) << daemon->log();
  // Back, but nothing moves until the operator clears the fault; then the board's position is
  // the robot's (the state's target steps are the board's), and nothing moves by itself.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(lcm.state.mode, "fault");
  EXPECT_FALSE(rig.board->moving());
  const CtlResult cleared = ctl(url, "clear");
  ASSERT_EQ(cleared.exit_code, 0) << cleared.err << cleared.ack.dump();
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.state.mode == "idle"; }, 5)) << lcm.state.mode;
  const std::vector<std::int64_t> at = rig.board_steps();
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.state.target_steps == at && lcm.state.board_valid; }, 5));
  EXPECT_EQ(lcm.state.reported_steps, at);
  EXPECT_FALSE(lcm.state.homed);  // never homed in this test; a reset would also have cleared it
  if (c.power_cycle) {
    EXPECT_EQ(at, (std::vector<std::int64_t>{0, 0, 0, 0}));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(rig.board_steps(), at);
  // And the link works again.
  const CtlResult again = ctl(url, "goto 500 470 --wait");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  daemon->signal(SIGTERM);
  EXPECT_EQ(daemon->wait(20), std::optional<int>(0)) << daemon->log();
}

INSTANTIATE_TEST_SUITE_P(Daemon, BoardUnplugged,
                         ::testing::Values(Case{false, false}, Case{false, true}, Case{true, false}, Case{true, true}),
                         [](const auto& param_info) {
                           return std::string(param_info.param.mid_path ? "MidPath" : "AtRest") +
                                  (param_info.param.power_cycle ? "BoardReset" : "PositionKept");
                         });

// kill -9 mid-path (the board runs out its buffered lines meanwhile), then the daemon started
// again on the same board: it adopts where the board is, measures the effector with the camera
// and reports both.
TEST(DaemonRestart, AfterSigkillTheBoardsPositionIsAdoptedAndReportedBesideTheCamera) {
  BoardRig rig("sigkill");
  ASSERT_NE(rig.board, nullptr);
  const std::string url = test_lcm_url();
  auto first = rig.start_daemon(url, "first.log");
  ASSERT_TRUE(wait_for_daemon(url, 30)) << first->log();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(ctl(url, "goto 560 520").exit_code, 0);
  {
    Listener lcm(url);
    ASSERT_TRUE(lcm.wait_until([&] { return rig.board->moving(); }, 10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  first->signal(SIGKILL);
  ASSERT_TRUE(first->wait(5).has_value());
  for (int i = 0; i < 100 && rig.board->moving(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_FALSE(rig.board->moving());
  const std::vector<std::int64_t> at = rig.board_steps();
  ASSERT_NE(at, (std::vector<std::int64_t>{0, 0, 0, 0}));

  auto second = rig.start_daemon(url, "second.log");
  Listener lcm(url);
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.states > 0 && lcm.state.measured_valid && lcm.state.board_valid; }, 30))
      << second->log();
  // The board's position is the robot's: target steps, reported steps and the board unmoved.
  EXPECT_EQ(lcm.state.target_steps, at);
  EXPECT_EQ(lcm.state.reported_steps, at);
  EXPECT_EQ(rig.board_steps(), at);
  EXPECT_EQ(lcm.state.mode, "idle");
  EXPECT_FALSE(lcm.state.homed);
  // Both poses reported: the board's (forward kinematics of its steps) and the camera's.
  MotorSteps steps{};
  for (std::size_t i = 0; i < kCables; ++i) steps[i] = at[i];
  const Eigen::Vector2d board_pose = rig.model->forward(rig.model->lengths_for_steps(steps)).pose_mm;
  EXPECT_NEAR(lcm.state.board.x_mm, board_pose.x(), 1e-3);
  EXPECT_NEAR(lcm.state.board.y_mm, board_pose.y(), 1e-3);
  EXPECT_NEAR(lcm.state.commanded.x_mm, board_pose.x(), 1e-3);
  EXPECT_GT(lcm.state.measured.x_mm, 0.0);
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.healths > 0; }, 5));
  EXPECT_TRUE(has(lcm.health.link_status, "board found: position adopted, at (")) << lcm.health.link_status;
  EXPECT_TRUE(has(second->log(), "board found: position adopted")) << second->log();
  second->signal(SIGTERM);
  EXPECT_EQ(second->wait(20), std::optional<int>(0)) << second->log();
}

}  // namespace
}  // namespace cdpr::test
