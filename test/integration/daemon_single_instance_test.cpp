// One daemon per robot: a second cdpr-servod on the LCM URL, the state directory or the serial
// port of a running one refuses to start with one line naming the other, before it touches the
// board; `cdpr board` on the port a daemon holds is refused the same way. The running daemon
// never notices: its state keeps counting up and it stays out of fault.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <thread>

#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct StateWatch {
  explicit StateWatch(const std::string& url) : bus(std::move(*io::open_lcm_bus(url))) {
    (void)bus->subscribe("CDPR_STATE", [this](std::string_view, std::span<const std::uint8_t> d) {
      auto m = io::decode_message<cdpr::state_t>(d);
      if (!m) return;
      if (count > 0 && (m->sequence <= last.sequence || m->instance_id != last.instance_id)) ++out_of_order;
      last = *m;
      ++count;
    });
  }
  bool wait_for(int n, double timeout_s) {
    const double end = now_s() + timeout_s;
    while (count < n && now_s() < end) (void)bus->handle(0.05);
    return count >= n;
  }
  std::unique_ptr<io::Bus> bus;
  cdpr::state_t last;
  int count = 0, out_of_order = 0;
};

std::string hex(std::int64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(id));
  return buf;
}

// The simulated board's port, from the daemon's start-up line.
std::string sim_port(const std::string& log) {
  const std::string key = "simulated board on ";
  const auto at = log.find(key);
  if (at == std::string::npos) return "";
  const auto end = log.find(')', at);
  return log.substr(at + key.size(), end - at - key.size());
}

TEST(OneDaemonPerRobot, ASecondOnTheSameUrlStateDirectoryOrBoardIsRefusedAndTheFirstGoesOn) {
  const TempDir tmp("single-instance-");
  const std::string dir = tmp.path().string();
  const std::string config = CDPR_SOURCE_DIR "/config/sim.yaml";
  const std::string url = test_lcm_url(), state = dir + "/state";
  ChildProcess first({servod_exe(), "--config", config, "--lcm-url", url, "--state-dir", state}, {}, dir + "/first.log");
  StateWatch watch(url);
  ASSERT_TRUE(watch.wait_for(5, 60)) << first.log();
  const std::int64_t first_id = watch.last.instance_id;

  // The same URL (its own state directory): it would run every command a second time.
  ChildProcess same_url({servod_exe(), "--config", config, "--lcm-url", url, "--state-dir", dir + "/other"}, {},
                        dir + "/same_url.log");
  EXPECT_EQ(same_url.wait(60), std::optional<int>(1)) << same_url.log();
  EXPECT_THAT(same_url.log(), HasSubstr("cdpr-servod: another cdpr-servod publishes CDPR_STATE (instance " +
                                        hex(first_id) + ") on " + url + "; one daemon per robot"));

  // The same state directory (its own URL): two daemons would overwrite one calibration.
  const std::string other_url = "udpm://239.255.76.67:" + std::to_string(9000 + getpid() % 500) + "?ttl=0";
  ChildProcess same_state({servod_exe(), "--config", config, "--lcm-url", other_url, "--state-dir", state}, {},
                          dir + "/same_state.log");
  EXPECT_EQ(same_state.wait(60), std::optional<int>(1)) << same_state.log();
  EXPECT_THAT(same_state.log(), HasSubstr("cdpr-servod: state directory " + state + " is in use: " + state +
                                          "/cdpr-servod.lock: held by pid " + std::to_string(first.pid()) +
                                          " (cdpr-servod); one daemon per robot"));

  // The board the first one drives: `cdpr board` must not write a byte to it.
  const std::string port = sim_port(first.log());
  ASSERT_FALSE(port.empty()) << first.log();
  const RunResult board = run(cdpr_exe() + " board --config " + config + " --port " + port + " info");
  EXPECT_EQ(board.exit_code, 1) << board.out << board.err;
  EXPECT_THAT(board.err, HasSubstr(port + ": in use by pid " + std::to_string(first.pid()) + " (cdpr-servod)"));

  // The first daemon went on as if nothing happened: one instance, its sequence only growing.
  const int seen = watch.count;
  ASSERT_TRUE(watch.wait_for(seen + 50, 30));
  EXPECT_EQ(watch.out_of_order, 0);
  EXPECT_EQ(watch.last.instance_id, first_id);
  EXPECT_NE(watch.last.mode, "fault") << watch.last.fault;
  ASSERT_TRUE(first.running()) << first.log();
  first.signal(SIGTERM);
  EXPECT_EQ(first.wait(30), std::optional<int>(0)) << first.log();

  // Its lock went with it: the state directory can be taken again.
  ChildProcess next({servod_exe(), "--config", config, "--lcm-url", url, "--state-dir", state}, {}, dir + "/next.log");
  StateWatch again(url);
  EXPECT_TRUE(again.wait_for(5, 60)) << next.log();
  next.signal(SIGTERM);
  EXPECT_EQ(next.wait(30), std::optional<int>(0)) << next.log();
}

}  // namespace
}  // namespace cdpr::test
