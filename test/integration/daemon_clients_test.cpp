// Clients notice what happens to the daemon: `cdpr ctl --wait` ends within seconds (exit 3, a
// reason) when the daemon that accepted its command dies, instead of waiting out its timeout;
// Ctrl-C during `--wait` stops the command it started.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include <cdpr/command_ack_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// The acks on the bus, to see when the daemon accepted something.
struct AckListener {
  explicit AckListener(const std::string& url) : bus(std::move(*io::open_lcm_bus(url))) {
    (void)bus->subscribe("CDPR_COMMAND_ACK", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::command_ack_t>(d)) acks.push_back(*m);
    });
  }
  bool wait_accepted(const std::string& name, double timeout_s) {
    const double end = now_s() + timeout_s;
    while (now_s() < end) {
      (void)bus->handle(0.05);
      for (const auto& a : acks) {
        if (a.name == name && a.accepted) return true;
      }
    }
    return false;
  }
  std::unique_ptr<io::Bus> bus;
  std::vector<cdpr::command_ack_t> acks;
};

std::unique_ptr<ChildProcess> start_daemon(const std::string& url, const std::string& dir) {
  std::filesystem::create_directories(dir);
  return std::make_unique<ChildProcess>(
      std::vector<std::string>{servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url,
                               "--state-dir", dir},
      std::vector<std::string>{}, dir + "/servod.log");
}

std::unique_ptr<ChildProcess> start_ctl_wait(const std::string& url, const std::string& log) {
  return std::make_unique<ChildProcess>(
      std::vector<std::string>{cdpr_exe(), "ctl", "--lcm-url", url, "--wait", "circle", "470", "450", "50"},
      std::vector<std::string>{}, log);
}

// A daemon on the simulator and `cdpr ctl --wait circle ...` running against it, accepted.
struct CircleUnderWait : ::testing::Test {
  void start(const std::string& name) {
    const std::string dir = testing::TempDir() + "/" + name;
    url = test_lcm_url();
    daemon = start_daemon(url, dir);
    ASSERT_TRUE(wait_for_daemon(url, 60)) << daemon->log();
    acks = std::make_unique<AckListener>(url);
    ctl = start_ctl_wait(url, dir + "/ctl.log");
    ASSERT_TRUE(acks->wait_accepted("circle", 10)) << ctl->log();
  }
  std::string url;
  std::unique_ptr<ChildProcess> daemon, ctl;
  std::unique_ptr<AckListener> acks;
};

TEST_F(CircleUnderWait, CtlWaitEndsWithinSecondsWhenTheDaemonDies) {
  ASSERT_NO_FATAL_FAILURE(start("clients_dies"));
  daemon->signal(SIGKILL);
  const double killed_at = now_s();
  const std::optional<int> code = ctl->wait(15);
  const double took_s = now_s() - killed_at;
  ASSERT_TRUE(code) << "cdpr ctl --wait still waiting 15 s after the daemon died";
  EXPECT_EQ(*code, 3) << ctl->log();
  EXPECT_LT(took_s, 4.0);
  EXPECT_NE(ctl->log().find("stopped publishing"), std::string::npos) << ctl->log();
}

TEST_F(CircleUnderWait, CtrlCDuringWaitSendsStop) {
  ASSERT_NO_FATAL_FAILURE(start("clients_ctrl_c"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ctl->signal(SIGINT);
  const std::optional<int> code = ctl->wait(10);
  ASSERT_TRUE(code) << ctl->log();
  EXPECT_EQ(*code, 1) << ctl->log();
  EXPECT_NE(ctl->log().find("interrupted: sent stop (accepted)"), std::string::npos) << ctl->log();
  EXPECT_TRUE(acks->wait_accepted("stop", 5));
  // The circle ends (stopped), it does not run on.
  bool circle_done = false;
  const double end = now_s() + 10;
  while (now_s() < end && !circle_done) {
    (void)acks->bus->handle(0.05);
    for (const auto& a : acks->acks) circle_done = circle_done || (a.name == "circle" && a.done);
  }
  EXPECT_TRUE(circle_done);
  daemon->signal(SIGTERM);
  EXPECT_EQ(daemon->wait(20), std::optional<int>(0)) << daemon->log();
}

}  // namespace
}  // namespace cdpr::test
