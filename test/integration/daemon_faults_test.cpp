// cdpr-servod survives bad input and broken hardware and says so: corrupt frames are counted,
// a frame source that stops is reported, a serial port that disappears is a fault with the
// motion stopped (and reopening it is tried, with back-off), malformed LCM commands are refused or ignored; the daemon stays up and exits
// 0 on SIGTERM.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "daemon_client_support.hpp"
#include "daemon_listener.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;

TEST(DaemonFaults, CorruptFramesEndOfFramesAndAVanishedPortAreReportedNotFatal) {
  const std::string dir = testing::TempDir() + "/daemon_faults";
  fs::remove_all(dir);
  fs::create_directories(dir + "/frames");
  // Recorded frames with a truncated one among them, replayed once.
  fs::copy_file(CDPR_SOURCE_DIR "/data/frames/clean_00.jpg", dir + "/frames/a.jpg");
  const std::string jpeg = read_text(CDPR_SOURCE_DIR "/data/frames/clean_01.jpg");
  std::ofstream(dir + "/frames/b.jpg", std::ios::binary) << jpeg.substr(0, jpeg.size() / 3);
  fs::copy_file(CDPR_SOURCE_DIR "/data/frames/clean_02.jpg", dir + "/frames/c.jpg");

  // An external simulated board on a pty, so the test can pull the plug.
  const std::string sim_log = dir + "/sim.log";
  auto board = std::make_unique<ChildProcess>(
      std::vector<std::string>{cdpr_exe(), "sim", "controller", "--config", CDPR_SOURCE_DIR "/config/sim.yaml"},
      std::vector<std::string>{}, sim_log);
  std::string port;
  for (int i = 0; i < 100 && port.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::istringstream first(read_text(sim_log));
    std::getline(first, port);
    if (port.rfind("/dev/", 0) != 0) port.clear();
  }
  ASSERT_FALSE(port.empty()) << read_text(sim_log);

  const std::string config = dir + "/config.yaml";
  {
    std::ofstream out(config);
    out << read_text(CDPR_SOURCE_DIR "/data/frames/clean.yaml") << "\nboard:\n  port: " << port
        << "\ncapture:\n  source: files\n  files:\n    path: " << dir << "/frames\n    rate_hz: 10\n    loop: false\n";
  }
  const std::string url = test_lcm_url();
  ChildProcess daemon({servod_exe(), "--config", config, "--lcm-url", url}, {}, dir + "/servod.log");
  Listener lcm(url);
  ASSERT_TRUE(lcm.wait_until([&] { return lcm.healths > 0; }, 30)) << daemon.log();

  // The corrupt frame is counted, the end of the frames is reported, the daemon keeps running.
  EXPECT_TRUE(lcm.wait_until([&] { return lcm.health.frames_corrupt >= 1 && lcm.health.camera_status.find("ended") != std::string::npos; }, 20))
      << lcm.health.camera_status << " corrupt " << lcm.health.frames_corrupt;
  EXPECT_GE(lcm.health.frames_captured, 2);
  EXPECT_EQ(lcm.health.thread_count, 5);
  ASSERT_TRUE(daemon.running()) << daemon.log();

  // A malformed command on the bus (wrong argument count) is refused with a reason; garbage
  // bytes on the command channel are ignored.
  cdpr::command_t bad;
  bad.id = 4242;
  bad.name = "goto";
  bad.arg_count = 1;
  bad.args = {1.0};
  std::vector<std::uint8_t> scratch;
  ASSERT_TRUE(io::publish_message(*lcm.bus, "CDPR_COMMAND", bad, scratch));
  const std::uint8_t garbage[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 255, 255, 255, 255};
  ASSERT_TRUE(lcm.bus->publish("CDPR_COMMAND", garbage));
  EXPECT_TRUE(lcm.wait_until([&] {
    for (const auto& a : lcm.acks) if (a.id == 4242 && !a.accepted && !a.reason.empty()) return true;
    return false;
  }, 10));

  // The port disappears: a fault with the reason, motion stopped, the daemon still up.
  board->signal(SIGKILL);
  board->wait(5);
  EXPECT_TRUE(lcm.wait_until([&] { return lcm.state.mode == "fault"; }, 15)) << lcm.state.mode;
  EXPECT_FALSE(lcm.state.fault.empty());
  EXPECT_TRUE(lcm.wait_until([&] { return lcm.health.link_status.find("board lost: ") != std::string::npos &&
                                           lcm.health.link_status.find("; reopening in ") != std::string::npos; }, 5))
      << lcm.health.link_status;
  const CtlResult refused = ctl(url, "goto 470 450");
  EXPECT_EQ(refused.exit_code, 1) << refused.err;
  ASSERT_TRUE(daemon.running()) << daemon.log();

  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(20), std::optional<int>(0)) << daemon.log();
}

}  // namespace
}  // namespace cdpr::test
