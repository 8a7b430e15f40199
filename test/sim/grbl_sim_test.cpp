// The simulated grbl board through its real pty, byte for byte as a host sees it: welcome,
// $I, $$, ok/error, G4 P0 only after motion, error:8 for '$' while moving, reset during motion ->
// ALARM:3 and $X, grblHAL's sticky error, whole-step rounding, RX overflow counting, jog cancel.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include "cdpr/sim/grbl_sim.hpp"

namespace cdpr {
namespace {

// A minimal host: raw fd on the pty slave, line reads with a timeout.
class Host {
 public:
  explicit Host(const std::string& path) : fd_(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK)) {}
  ~Host() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  void send(const std::string& s) { ASSERT_EQ(::write(fd_, s.data(), s.size()), static_cast<ssize_t>(s.size())); }
  /// Next non-empty line, "" after timeout.
  std::string line(double timeout_s = 2.0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        std::string l = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        if (!l.empty() && l.back() == '\r') l.pop_back();
        if (!l.empty()) return l;
        continue;
      }
      pollfd p{fd_, POLLIN, 0};
      ::poll(&p, 1, 5);
      char b[256];
      const ssize_t n = ::read(fd_, b, sizeof b);
      if (n > 0) buf_.append(b, static_cast<std::size_t>(n));
    }
    return "";
  }
  /// Lines up to and including the first ok / error:N.
  std::vector<std::string> reply(double timeout_s = 2.0) {
    std::vector<std::string> out;
    while (true) {
      std::string l = line(timeout_s);
      if (l.empty()) return out;
      if (l[0] == '<') continue;  // status reports may interleave
      out.push_back(l);
      if (l == "ok" || l.rfind("error:", 0) == 0) return out;
    }
  }
  /// Polls the status until it contains `what` (up to timeout_s); returns the last report.
  std::string status_until(const std::string& what, double timeout_s = 5.0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::string st;
    while (std::chrono::steady_clock::now() < deadline) {
      st = status();
      if (st.find(what) != std::string::npos) return st;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return st;
  }
  std::string status() {
    send("?");
    for (int i = 0; i < 50; ++i) {
      std::string l = line();
      if (!l.empty() && l[0] == '<') return l;
    }
    return "";
  }

 private:
  int fd_;
  std::string buf_;
};

std::unique_ptr<sim::GrblSim> start(bool classic, std::vector<std::pair<int, double>> settings = {}) {
  sim::GrblSimOptions o;
  o.classic = classic;
  o.settings = std::move(settings);
  auto s = sim::GrblSim::start(o);
  EXPECT_TRUE(s);
  return std::move(*s);
}

// Fast axes: 100 steps/mm, 60000 mm/min, 5000 mm/s^2.
std::vector<std::pair<int, double>> fast() {
  std::vector<std::pair<int, double>> v;
  for (int i = 0; i < 4; ++i) {
    v.emplace_back(100 + i, 100.0);
    v.emplace_back(110 + i, 60000.0);
    v.emplace_back(120 + i, 5000.0);
  }
  v.emplace_back(376, 0);
  return v;
}

TEST(GrblSim, WelcomeInfoAndSettings) {
  for (bool classic : {true, false}) {
    auto sim = start(classic);
    Host h(sim->port_path());
    ASSERT_TRUE(h.ok());
    h.send("\x18");
    EXPECT_EQ(h.line(), classic ? "Grbl 1.1h ['$' for help]" : "GrblHAL 1.1f ['$' or '$HELP' for help]");
    h.send("$I\n");
    const auto info = h.reply();
    ASSERT_GE(info.size(), 3u);
    EXPECT_EQ(info.back(), "ok");
    EXPECT_EQ(info[1], classic ? "[OPT:V,15,128]" : "[OPT:VNMSL,35,1024,4,0]");
    h.send("$$\n");
    const auto set = h.reply();
    EXPECT_EQ(set.back(), "ok");
    bool found = false;
    for (const auto& l : set) found = found || l == "$100=250.000";
    EXPECT_TRUE(found);
    h.send("$100=146.5634\n");
    EXPECT_EQ(h.reply().back(), "ok");
    EXPECT_NEAR(sim->setting(100), 146.5634, 1e-9);
    h.send("$999=1\n");
    EXPECT_EQ(h.reply().back(), "error:3");
    h.send("$100=-5\n");
    EXPECT_EQ(h.reply().back(), "error:4");
    h.send("G1X1Q5F100\n");
    EXPECT_EQ(h.reply().back(), "error:20");
  }
}

TEST(GrblSim, DwellIsAcknowledgedOnlyAfterMotionAndTargetsAreWholeSteps) {
  auto sim = start(false, fast());
  Host h(sim->port_path());
  h.send("G90G21\n");
  EXPECT_EQ(h.reply().back(), "ok");
  h.send("G1X10.004Y-5.0051Z0.333A2F30000\n");
  EXPECT_EQ(h.reply().back(), "ok");  // planned, not executed: ok comes at once
  EXPECT_TRUE(sim->moving());
  h.send("G4P0\n");
  EXPECT_EQ(h.reply().back(), "ok");
  EXPECT_FALSE(sim->moving());  // the G4 P0 ok means the planner ran empty
  const sim::SimSteps s = sim->position_steps();
  EXPECT_EQ(s[0], 1000);  // 10.004 mm * 100 = 1000.4 -> 1000 steps
  EXPECT_EQ(s[1], -501);
  EXPECT_EQ(s[2], 33);
  EXPECT_EQ(s[3], 200);
  EXPECT_NE(h.status().find("MPos:10.000,-5.010,0.330,2.000"), std::string::npos);
}

TEST(GrblSim, DollarCommandsWhileMovingAnswerError8) {
  auto sim = start(false);  // factory: 500 mm/min, slow
  Host h(sim->port_path());
  h.send("G1X20F500\n");
  EXPECT_EQ(h.reply().back(), "ok");
  h.send("$$\n");
  EXPECT_EQ(h.reply().back(), "error:8");
  h.send("$I\n");
  EXPECT_EQ(h.reply().back(), "error:8");
  h.send("$G\n");
  EXPECT_EQ(h.reply().back(), "ok");  // $G is allowed any time
}

TEST(GrblSim, ResetDuringMotionRaisesAlarm3UntilUnlocked) {
  auto sim = start(true);
  Host h(sim->port_path());
  h.send("G1X20F500\n");
  EXPECT_EQ(h.reply().back(), "ok");
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  h.send("\x18");
  EXPECT_EQ(h.line(), "ALARM:3");
  EXPECT_EQ(h.line(), "Grbl 1.1h ['$' for help]");
  EXPECT_EQ(h.line(), "[MSG:'$H'|'$X' to unlock]");
  EXPECT_FALSE(sim->moving());
  h.send("G1X1F100\n");
  EXPECT_EQ(h.reply().back(), "error:9");
  h.send("$X\n");
  const auto r = h.reply();
  EXPECT_EQ(r.front(), "[MSG:Caution: Unlocked]");
  EXPECT_EQ(r.back(), "ok");
  EXPECT_NE(h.status().find("<Idle"), std::string::npos);
}

TEST(GrblSim, ResetWhileHeldAtRestKeepsPositionWithoutAlarm) {
  auto sim = start(false);
  Host h(sim->port_path());
  h.send("G1X20F500\n");
  EXPECT_EQ(h.reply().back(), "ok");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  h.send("!");
  const std::string st = h.status_until("Hold:0");
  ASSERT_NE(st.find("Hold:0"), std::string::npos) << st;
  const sim::SimSteps before = sim->position_steps();
  EXPECT_GT(before[0], 0);
  h.send("\x18");
  EXPECT_EQ(h.line(), "GrblHAL 1.1f ['$' or '$HELP' for help]");
  EXPECT_EQ(sim->state_name(), "Idle");
  EXPECT_EQ(sim->position_steps(), before);
}

TEST(GrblSim, FeedHoldAndResume) {
  auto sim = start(false, fast());
  Host h(sim->port_path());
  h.send("G1X300F30000\n");
  EXPECT_EQ(h.reply().back(), "ok");
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  h.send("!");
  const std::string st = h.status_until("Hold:0");
  ASSERT_NE(st.find("Hold:0"), std::string::npos) << st;
  const auto held = sim->position_steps()[0];
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(sim->position_steps()[0], held);
  h.send("~");
  h.send("G4P0\n");
  EXPECT_EQ(h.reply(20.0).back(), "ok");
  EXPECT_EQ(sim->position_steps()[0], 30000);
}

TEST(GrblSim, GrblHalErrorIsStickyUntilAnEmptyLineClassicIsNot) {
  for (bool classic : {false, true}) {
    auto sim = start(classic);
    Host h(sim->port_path());
    h.send("G1X1\n");  // no feed rate yet
    EXPECT_EQ(h.reply().back(), "error:22");
    h.send("G21\n");
    EXPECT_EQ(h.reply().back(), classic ? "ok" : "error:22");
    h.send("\n");
    EXPECT_EQ(h.reply().back(), "ok");
    h.send("G21\n");
    EXPECT_EQ(h.reply().back(), "ok");
  }
}

TEST(GrblSim, OverfilledRxBufferDropsAndCountsBytes) {
  auto sim = start(true);  // 127 usable bytes
  Host h(sim->port_path());
  h.send("G1X100F10\n");  // slow: the planner fills, lines wait in the RX buffer
  std::string burst;
  for (int i = 0; i < 40; ++i) burst += "G1X" + std::to_string(101 + i) + "F10\n";
  h.send(burst);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const sim::GrblSimStats st = sim->stats();
  EXPECT_EQ(st.rx_usable, 127u);
  EXPECT_EQ(st.peak_rx_used, 127u);
  EXPECT_GT(st.rx_overflow_bytes, 0u);
}

TEST(GrblSim, JogCancelStopsAndDiscardsTheJog) {
  auto sim = start(false);
  Host h(sim->port_path());
  h.send("$J=G91X50F600\n");
  EXPECT_EQ(h.reply().back(), "ok");
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(h.status().find("<Jog"), std::string::npos);
  h.send("\x85");
  const std::string st = h.status_until("<Idle");
  EXPECT_NE(st.find("<Idle"), std::string::npos) << st;
  EXPECT_LT(sim->position_steps()[0], 50 * 250);
}

TEST(GrblSim, WorkPositionWithOffsetWhenAsked) {
  sim::GrblSimOptions o;
  o.settings = {{10, 0}};
  o.work_offset_mm = {1, 2, 3, 4, 0, 0};
  auto sim = sim::GrblSim::start(o);
  ASSERT_TRUE(sim);
  Host h((*sim)->port_path());
  const std::string st = h.status();
  EXPECT_NE(st.find("WPos:-1.000,-2.000,-3.000,-4.000"), std::string::npos) << st;
  EXPECT_NE(st.find("WCO:1.000,2.000,3.000,4.000"), std::string::npos) << st;
}

TEST(GrblSim, CriticalAlarmWaitsForReset) {
  auto sim = start(false);
  Host h(sim->port_path());
  sim->trigger_alarm(1);
  EXPECT_EQ(h.line(), "ALARM:1");
  EXPECT_EQ(h.line(), "[MSG:Reset to continue]");
  h.send("$X\n");
  EXPECT_EQ(h.line(0.2), "");  // ignored until the reset
  EXPECT_NE(h.status().find("<Alarm"), std::string::npos);
  h.send("\x18");
  EXPECT_EQ(h.line(), "GrblHAL 1.1f ['$' or '$HELP' for help]");
  EXPECT_EQ(h.line(), "[MSG:'$H'|'$X' to unlock]");
  h.send("$X\n");
  EXPECT_EQ(h.reply().back(), "ok");
}

}  // namespace
}  // namespace cdpr
