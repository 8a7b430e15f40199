// `cdpr ctl` from the shell against a fake daemon thread on a real LCM loopback URL: accepted,
// refused, failed, retransmitted, no daemon, malformed (nothing sent), --record, status.
// The fake daemon answers per command name (see FakeDaemon::on_command); like the real one, it
// treats a repeated id as the same command (acknowledged again, not run again).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

// Own ports per test process (ctest runs tests in parallel), away from the default 7667.
int daemon_port() { return 7700 + static_cast<int>(::getpid() % 200); }
std::string url_of(int port) { return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0"; }

// Points the fake daemon "measures" on `circle 470 450 50`: 0.2 mm outside the circle.
constexpr int kCirclePoints = 12;

constexpr std::int64_t kInstanceId = 0x5eed1234;  // the fake daemon's

class FakeDaemon {
 public:
  explicit FakeDaemon(std::string url) : url_(std::move(url)) {
    thread_ = std::thread([this] { loop(); });
    std::unique_lock lk(mu_);
    cv_ready_.wait(lk, [this] { return ready_; });
  }
  ~FakeDaemon() {
    stop_ = true;
    thread_.join();
  }
  std::vector<cdpr::command_t> received() {
    std::lock_guard lk(mu_);
    return received_;
  }
  bool ok() {
    std::lock_guard lk(mu_);
    return error_.empty();
  }
  std::string error() {
    std::lock_guard lk(mu_);
    return error_;
  }
  std::atomic<bool> telemetry{false};  // publish state + health every loop (for `ctl status`)

 private:
  void loop() {
    auto bus = io::open_lcm_bus(url_);
    if (!bus) {
      set_error(bus.error().message);
      set_ready();
      return;
    }
    bus_ = bus->get();
    auto sub = (*bus)->subscribe("CDPR_COMMAND", [this](std::string_view, std::span<const std::uint8_t> d) {
      auto c = io::decode_message<cdpr::command_t>(d);
      if (!c) return set_error(c.error().message);
      on_command(*c);
    });
    if (!sub) set_error(sub.error().message);
    set_ready();
    while (!stop_) {
      if (auto r = (*bus)->handle(0.02); !r) set_error(r.error().message);
      if (telemetry) {
        cdpr::state_t s{};
        s.mode = "idle";
        s.sequence = ++sequence_;
        s.homed = true;
        s.planned = {470, 450};
        s.cable_count = 4;
        s.cable_length_mm = {650, 651, 652, 653};
        s.target_steps = {1, 2, 3, 4};
        s.reported_steps = {1, 2, 3, 4};
        publish("CDPR_STATE", s);
        cdpr::health_t h{};
        h.frame_rate_hz = 30;
        h.camera_status = "ok";
        h.link_status = "ok";
        h.thread_count = 1;
        h.threads.resize(1);
        h.threads[0] = {"control", 12e-6, 40e-6, 0.002, 500, 1, 7, 3.5e-3};
        publish("CDPR_HEALTH", h);
      }
    }
    bus_ = nullptr;
  }

  void on_command(const cdpr::command_t& c) {
    bool repeated = false;
    {
      std::lock_guard lk(mu_);
      for (const auto& r : received_) repeated = repeated || r.id == c.id;
      received_.push_back(c);
    }
    const std::string& n = c.name;
    if (n == "calibrate" && !repeated) return;  // the first transmission is "lost"
    if (repeated && n != "calibrate") {
      ack(c, true, false, false, "");  // already running: acknowledge again, do not run again
      return;
    }
    if (n == "goto" && c.arg_count == 2 && c.args[0] > 2000) {
      ack(c, false, true, false, "outside the workspace: (5000, 450) is 4060 mm beyond the right edge");
      return;
    }
    ack(c, true, false, false, "");
    if (n == "line") return;  // accepted, never done
    if (n == "square") return ack(c, true, true, false, "landmarks lost for 0.5 s while moving");
    if (n == "home") return ack(c, true, true, true, "", {2.5, 0.3, 0.05});
    if (n == "circle") {
      cdpr::landmarks_t m{};
      m.mode = "track";
      for (int i = 0; i < kCirclePoints; ++i) {
        const double a = 2 * 3.14159265358979323846 * i / kCirclePoints;
        cdpr::state_t s{};
        s.mode = "moving";
        s.active_command_id = c.id;
        s.planned = {470 + 50 * std::cos(a), 450 + 50 * std::sin(a)};
        publish("CDPR_STATE", s);
        m.utime = 1'000'000 + 33'000 * i;
        m.frame_utime = m.utime - 40'000;
        m.frame_sequence = i;
        m.effector_valid = i != 5;  // one frame without the effector
        m.effector = {470 + 50.2 * std::cos(a), 450 + 50.2 * std::sin(a)};
        m.effector_sigma_mm[0] = 0.03;
        m.effector_sigma_mm[1] = 0.04;
        publish("CDPR_LANDMARKS", m);
      }
      return ack(c, true, true, true, "");
    }
    ack(c, true, true, true, "");  // stop, estop, clear, goto, path, calibrate: done at once
  }

  void ack(const cdpr::command_t& c, bool accepted, bool done, bool ok, const std::string& reason,
           std::vector<double> err = {}) {
    cdpr::command_ack_t a{};
    a.id = c.id;
    a.name = c.name;
    a.accepted = accepted;
    a.done = done;
    a.succeeded = ok;
    a.reason = reason;
    a.error_count = static_cast<std::int32_t>(err.size());
    a.error_mm = std::move(err);
    a.instance_id = kInstanceId;
    publish("CDPR_COMMAND_ACK", a);
  }

  template <class Msg>
  void publish(const char* channel, const Msg& m) {
    if (auto r = io::publish_message(*bus_, channel, m, scratch_); !r) set_error(r.error().message);
  }
  void set_error(std::string e) {
    std::lock_guard lk(mu_);
    if (error_.empty()) error_ = std::move(e);
  }
  void set_ready() {
    std::lock_guard lk(mu_);
    ready_ = true;
    cv_ready_.notify_all();
  }

  std::string url_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::condition_variable cv_ready_;
  bool ready_ = false;
  std::string error_;
  std::vector<cdpr::command_t> received_;
  io::Bus* bus_ = nullptr;  // daemon thread only
  std::vector<std::uint8_t> scratch_;
  std::int64_t sequence_ = 0;
};

class CtlCli : public testing::Test {
 protected:
  void SetUp() override { daemon_ = std::make_unique<FakeDaemon>(url_); }
  void TearDown() override { EXPECT_TRUE(daemon_->ok()) << daemon_->error(); }
  RunResult ctl(const std::string& args) { return run(cdpr_exe() + " ctl --lcm-url '" + url_ + "' " + args); }

  std::string url_ = url_of(daemon_port());
  std::unique_ptr<FakeDaemon> daemon_;
};

nlohmann::json parse_line(const std::string& out) {
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  return nlohmann::json::parse(out);
}

void expect_one_line(const std::string& err) {
  ASSERT_FALSE(err.empty());
  EXPECT_EQ(err.find('\n'), err.size() - 1) << "not one line: " << err;
}

TEST_F(CtlCli, AcceptedAndDonePrintsTheFinalAck) {
  const RunResult r = ctl("--timeout-s 5 --wait home");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parse_line(r.out);
  EXPECT_EQ(j["command"], "home");
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_TRUE(j["done"].get<bool>());
  EXPECT_TRUE(j["succeeded"].get<bool>());
  EXPECT_EQ(j["reason"], "");
  EXPECT_EQ(j["error_mm"], nlohmann::json::array({2.5, 0.3, 0.05}));
  EXPECT_GE(j["elapsed_s"].get<double>(), 0.0);
  EXPECT_EQ(j["instance_id"].get<std::int64_t>(), kInstanceId);  // which daemon answered
  const auto got = daemon_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, j["id"].get<std::int64_t>());
  EXPECT_GT(got[0].id, 0);
  EXPECT_EQ(got[0].name, "home");
}

TEST_F(CtlCli, WithoutWaitAcceptedIsEnough) {
  const RunResult r = ctl("--timeout-s 5 line 420 450 520 450");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parse_line(r.out);
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_FALSE(j["done"].get<bool>());
  const auto got = daemon_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].args, (std::vector<double>{420, 450, 520, 450}));
}

TEST_F(CtlCli, NegativeNumbersAndPathFilesAreArguments) {
  const std::string csv = testing::TempDir() + "/ctl_path.csv";
  std::ofstream(csv) << "x_mm,y_mm\n420,450\n520,450\n";
  RunResult r = ctl("--timeout-s 5 goto -5 450");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run("cd '" + testing::TempDir() + "' && " + cdpr_exe() + " ctl --lcm-url '" + url_ + "' --timeout-s 5 path ctl_path.csv");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto got = daemon_->received();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].args, (std::vector<double>{-5, 450}));
  EXPECT_EQ(got[1].name, "path");
  EXPECT_EQ(got[1].arg_count, 0);
  EXPECT_EQ(got[1].text.front(), '/') << "sent as an absolute path: " << got[1].text;
  EXPECT_NE(got[1].text.find("ctl_path.csv"), std::string::npos);
}

TEST_F(CtlCli, RefusedExitsOneWithTheReason) {
  const RunResult r = ctl("--timeout-s 5 --wait goto 5000 450");
  EXPECT_EQ(r.exit_code, 1);
  const auto j = parse_line(r.out);
  EXPECT_FALSE(j["accepted"].get<bool>());
  EXPECT_NE(j["reason"].get<std::string>().find("outside the workspace"), std::string::npos);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("refused: outside the workspace"), std::string::npos) << r.err;
}

TEST_F(CtlCli, FailedCommandExitsOneWithTheReason) {
  const RunResult r = ctl("--timeout-s 5 --wait square 470 450 100");
  EXPECT_EQ(r.exit_code, 1);
  const auto j = parse_line(r.out);
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_TRUE(j["done"].get<bool>());
  EXPECT_FALSE(j["succeeded"].get<bool>());
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("failed: landmarks lost"), std::string::npos) << r.err;
}

TEST_F(CtlCli, LostCommandIsRetransmittedWithTheSameId) {
  const RunResult r = ctl("--timeout-s 5 calibrate");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parse_line(r.out);
  const auto got = daemon_->received();
  ASSERT_GE(got.size(), 2u);
  for (const auto& c : got) EXPECT_EQ(c.id, j["id"].get<std::int64_t>());
}

TEST_F(CtlCli, AcceptedButNotDoneInTimeExitsThree) {
  const RunResult r = ctl("--timeout-s 5 --wait --wait-timeout-s 0.5 line 420 450 520 450");
  EXPECT_EQ(r.exit_code, 3);
  const auto j = parse_line(r.out);
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_FALSE(j["done"].get<bool>());
  expect_one_line(r.err);
}

TEST_F(CtlCli, NoDaemonExitsThreeWithinTheTimeout) {
  const std::string silent = url_of(daemon_port() + 1000);  // nobody listens there
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = run(cdpr_exe() + " ctl --lcm-url '" + silent + "' --timeout-s 0.7 home");
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.exit_code, 3);
  expect_one_line(r.err);
  EXPECT_NE(r.err.find("no acknowledgement"), std::string::npos) << r.err;
  const auto j = parse_line(r.out);
  EXPECT_FALSE(j["accepted"].get<bool>());
  // A hang guard, not a speed check: the call ends at its timeout, not whenever.
  EXPECT_LT(took_s, 0.7 + 10.0);
  EXPECT_TRUE(daemon_->received().empty());

  const RunResult s = run(cdpr_exe() + " ctl --lcm-url '" + silent + "' --timeout-s 0.3 status");
  EXPECT_EQ(s.exit_code, 3);
  EXPECT_TRUE(s.out.empty());
  expect_one_line(s.err);
}

TEST_F(CtlCli, MalformedCommandsExitTwoAndSendNothing) {
  const std::string dir = testing::TempDir();
  for (const std::string& args : {std::string("goto 1"), std::string("circle 470 450 abc"), std::string("fly 1 2"),
                                  std::string("path"), std::string("path /nonexistent/p.csv"),
                                  std::string("calibrate 2.5"), std::string("goto 1 nan"), std::string(""),
                                  std::string("--timeout-s 0 home"), std::string("status extra"),
                                  std::string("--record /nonexistent/dir/r.csv circle 470 450 50")}) {
    const RunResult r = ctl(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
    expect_one_line(r.err);
  }
  // A good command afterwards is the only one the daemon ever saw (LCM keeps one sender's order,
  // and the malformed ones exited before it was sent).
  ASSERT_EQ(ctl("--timeout-s 5 stop").exit_code, 0);
  const auto got = daemon_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].name, "stop");
}

TEST_F(CtlCli, RecordWritesTheMeasurementsBetweenAcceptAndDone) {
  const std::string csv = testing::TempDir() + "/ctl_record.csv";
  std::remove(csv.c_str());
  const RunResult r = ctl("--timeout-s 5 --record " + csv + " circle 470 450 50");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(parse_line(r.out)["done"].get<bool>());  // --record implies --wait
  std::ifstream in(csv);
  ASSERT_TRUE(in) << csv;
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm,true_x_mm,true_y_mm");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    rows.push_back(f);
  }
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(kCirclePoints));
  for (int i = 0; i < kCirclePoints; ++i) {
    const auto& f = rows[static_cast<std::size_t>(i)];
    ASSERT_EQ(f.size(), 11u) << i;
    EXPECT_EQ(f[9], "") << "no simulator, no truth";
    const double a = 2 * 3.14159265358979323846 * i / kCirclePoints;
    EXPECT_NEAR(std::stod(f[0]) - std::stod(f[1]), 0.040, 1e-6) << "frame age " << i;
    EXPECT_NEAR(std::stod(f[7]), 470 + 50 * std::cos(a), 1e-3) << i;
    EXPECT_NEAR(std::stod(f[8]), 450 + 50 * std::sin(a), 1e-3) << i;
    if (i == 5) {
      EXPECT_EQ(f[2], "0");
      EXPECT_EQ(f[3], "");
      continue;
    }
    EXPECT_EQ(f[2], "1");
    EXPECT_NEAR(std::stod(f[3]), 470 + 50.2 * std::cos(a), 1e-3) << i;
    EXPECT_NEAR(std::stod(f[4]), 450 + 50.2 * std::sin(a), 1e-3) << i;
    EXPECT_NEAR(std::stod(f[6]), 0.04, 1e-6);
  }
}

TEST_F(CtlCli, StatusPrintsLatestStateAndHealth) {
  daemon_->telemetry = true;
  const RunResult r = ctl("--timeout-s 5 status");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = parse_line(r.out);
  ASSERT_TRUE(j["state"].is_object()) << r.out;
  EXPECT_EQ(j["state"]["mode"], "idle");
  EXPECT_TRUE(j["state"]["homed"].get<bool>());
  EXPECT_EQ(j["state"]["cable_length_mm"].size(), 4u);
  ASSERT_TRUE(j["health"].is_object()) << r.out;
  EXPECT_EQ(j["health"]["camera_status"], "ok");
  // Each loop: its period, the last health period's figures and the totals since the start.
  ASSERT_EQ(j["health"]["threads"].size(), 1u) << r.out;
  const auto& t = j["health"]["threads"][0];
  EXPECT_EQ(t["name"], "control");
  EXPECT_DOUBLE_EQ(t["period_s"].get<double>(), 0.002);
  EXPECT_EQ(t["loops"], 500);
  EXPECT_EQ(t["overruns"], 1);
  EXPECT_EQ(t["overruns_total"], 7);
  EXPECT_DOUBLE_EQ(t["loop_max_s"].get<double>(), 40e-6);
  EXPECT_DOUBLE_EQ(t["loop_max_total_s"].get<double>(), 3.5e-3);
  EXPECT_TRUE(daemon_->received().empty());  // status sends nothing
}

TEST_F(CtlCli, UrlFromEnvironmentElseConfig) {
  // Run where there is no config/default.yaml, so only what the test gives counts.
  const std::string dir = testing::TempDir();
  const std::string in_dir = "cd '" + dir + "' && ";
  const std::string silent = url_of(daemon_port() + 1000);
  const std::string cfg = dir + "/ctl_url.yaml";
  std::ofstream(cfg) << "robot:\n  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]\nlcm:\n  url: \"" << url_ << "\"\n";
  RunResult r = run(in_dir + "env -u LCM_DEFAULT_URL " + cdpr_exe() + " ctl --config " + cfg + " --timeout-s 5 stop");
  EXPECT_EQ(r.exit_code, 0) << "config lcm.url: " << r.err;
  r = run(in_dir + "LCM_DEFAULT_URL='" + url_ + "' " + cdpr_exe() + " ctl --timeout-s 5 clear");
  EXPECT_EQ(r.exit_code, 0) << "LCM_DEFAULT_URL: " << r.err;
  r = run(in_dir + "LCM_DEFAULT_URL='" + silent + "' " + cdpr_exe() + " ctl --config " + cfg + " --timeout-s 0.4 estop");
  EXPECT_EQ(r.exit_code, 3) << "LCM_DEFAULT_URL wins over the config";
  r = run(in_dir + "LCM_DEFAULT_URL='" + silent + "' " + cdpr_exe() + " ctl --lcm-url '" + url_ + "' --timeout-s 5 stop");
  EXPECT_EQ(r.exit_code, 0) << "--lcm-url wins: " << r.err;
  const auto got = daemon_->received();
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].name, "stop");
  EXPECT_EQ(got[1].name, "clear");
  EXPECT_EQ(got[2].name, "stop");
}

TEST(CtlCliHelp, HelpListsTheCommands) {
  const RunResult r = run(cdpr_exe() + " ctl --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* w : {"home", "goto X Y", "circle CX CY R", "path FILE.csv", "status", "--record", "--wait-timeout-s"}) {
    EXPECT_NE(r.out.find(w), std::string::npos) << w;
  }
}

}  // namespace
}  // namespace cdpr::test
