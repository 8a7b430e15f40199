// cdpr-servod under a stand-in for systemd's notify socket: READY once running, WATCHDOG fed
// while the control loop ticks and no longer once it stalls (so systemd would restart it),
// STATUS lines, and SIGTERM: STOPPING, motion stopped in order, exit 0.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <cdpr/command_ack_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"

namespace cdpr::test {
namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// The notify socket systemd would create: a datagram socket the daemon's sd_notify() writes to.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    std::filesystem::remove(path);
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    path.copy(a.sun_path, sizeof(a.sun_path) - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    timeval tv{0, 100000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  ~NotifySocket() {
    close(fd_);
    std::filesystem::remove(path_);
  }
  struct Message {
    double t_s;
    std::string text;
  };
  /// Receives for `duration_s`, appending to messages().
  void receive_for(double duration_s) {
    const double end = now_s() + duration_s;
    char buf[4096];
    while (now_s() < end) {
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n > 0) messages_.push_back({now_s(), std::string(buf, static_cast<std::size_t>(n))});
    }
  }
  /// Receives until a message containing `text` arrives (true) or timeout_s passes.
  bool wait_for(const std::string& text, double timeout_s) {
    const double end = now_s() + timeout_s;
    while (now_s() < end) {
      const std::size_t before = messages_.size();
      receive_for(0.1);
      for (std::size_t i = before; i < messages_.size(); ++i) {
        if (messages_[i].text.find(text) != std::string::npos) return true;
      }
    }
    return false;
  }
  int count(const std::string& text, double from_s, double to_s) const {
    int n = 0;
    for (const Message& m : messages_) {
      if (m.t_s >= from_s && m.t_s < to_s && m.text.find(text) != std::string::npos) ++n;
    }
    return n;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<Message> messages_;
};

TEST(DaemonSystemd, WatchdogIsFedOnlyWhileTheControlLoopRuns) {
  const std::string dir = testing::TempDir() + "/systemd_watchdog";
  std::filesystem::create_directories(dir);
  NotifySocket notify(dir + "/notify.sock");
  const std::string url = test_lcm_url();
  constexpr double kStallAfter_s = 6.0;
  ChildProcess daemon({servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url,
                       "--debug-stall-control-after-s", std::to_string(kStallAfter_s)},
                      {"NOTIFY_SOCKET=" + notify.path(), "WATCHDOG_USEC=1000000"}, dir + "/servod.log");
  ASSERT_TRUE(notify.wait_for("READY=1", 30)) << daemon.log();
  // The stall clock starts with the threads, just before READY.
  const double ready = now_s();
  const double stalled = ready + kStallAfter_s + 1.0;  // two watchdog feed periods of margin
  notify.receive_for(stalled - now_s());
  notify.receive_for(3.0);
  const double end = now_s();
  ASSERT_TRUE(daemon.running()) << daemon.log();
  // Fed every 0.5 s (half of WATCHDOG_USEC) while running; not once after the stall, although
  // the main thread is alive and still sends STATUS.
  const double fed_window = std::max(0.0, stalled - 1.0 - ready);
  EXPECT_GE(notify.count("WATCHDOG=1", ready, stalled - 1.0), static_cast<int>(fed_window / 0.5) - 1);
  EXPECT_EQ(notify.count("WATCHDOG=1", stalled, end), 0);
  EXPECT_GE(notify.count("STATUS=", stalled, end), 2);

  daemon.signal(SIGTERM);
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 10));
  EXPECT_EQ(daemon.wait(20), std::optional<int>(0)) << daemon.log();
}

TEST(DaemonSystemd, SigtermStopsTheMotionInOrderAndExitsZero) {
  const std::string dir = testing::TempDir() + "/systemd_sigterm";
  std::filesystem::create_directories(dir);
  const std::string url = test_lcm_url();
  ChildProcess daemon({servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url}, {},
                      dir + "/servod.log");
  ASSERT_TRUE(wait_for_daemon(url, 60)) << daemon.log();
  auto bus = io::open_lcm_bus(url);
  ASSERT_TRUE(bus);
  std::vector<cdpr::command_ack_t> acks;
  ASSERT_TRUE((*bus)->subscribe("CDPR_COMMAND_ACK", [&](std::string_view, std::span<const std::uint8_t> d) {
    if (auto m = io::decode_message<cdpr::command_ack_t>(d)) acks.push_back(*m);
  }));
  const CtlResult c = ctl(url, "circle 470 450 50");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const std::int64_t id = c.ack.value("id", std::int64_t{0});
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // moving
  daemon.signal(SIGTERM);
  const double end = now_s() + 20;
  bool done = false;
  while (now_s() < end && !done) {
    (void)(*bus)->handle(0.1);
    for (const auto& a : acks) done = done || (a.id == id && a.done);
    if (!daemon.running()) {
      (void)(*bus)->handle(0.2);
      for (const auto& a : acks) done = done || (a.id == id && a.done);
      break;
    }
  }
  EXPECT_EQ(daemon.wait(20), std::optional<int>(0)) << daemon.log();
  // The circle was cut short by the orderly stop, and said so before the daemon exited.
  bool stopped = false;
  for (const auto& a : acks) stopped = stopped || (a.id == id && a.done && !a.succeeded);
  EXPECT_TRUE(stopped) << daemon.log();
}

}  // namespace
}  // namespace cdpr::test
