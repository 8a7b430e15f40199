// The latency breakdown a running daemon reports (`cdpr ctl status`, from CDPR_HEALTH) while a
// circle runs on the simulator: every stage present, stages in order (each counted from the
// capture time, so per frame and in every percentile they never decrease), the daemon's own
// part within the whole, the simulator's render time reported, tracked frames decoded in part.
// Figures only, never timing bounds.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>

#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

TEST(DaemonLatency, StatusReportsEveryStageInOrderWhileACircleRuns) {
  const std::string dir = testing::TempDir() + "/latency";
  std::filesystem::create_directories(dir);
  const std::string url = test_lcm_url();
  ChildProcess daemon({servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url}, {},
                      dir + "/servod.log");
  ASSERT_TRUE(wait_for_daemon(url, 60)) << daemon.log();
  ASSERT_EQ(ctl(url, "circle 470 450 50").exit_code, 0);
  nlohmann::json h;
  for (int i = 0; i < 20; ++i) {
    const CtlResult s = ctl(url, "--timeout-s 2 status");
    ASSERT_EQ(s.exit_code, 0) << s.err;
    h = s.ack["health"];
    if (h.is_object() && h["latency"]["frames"].get<int>() > 0 && h["frames_partial"].get<int>() > 0) break;
  }
  ASSERT_TRUE(h.is_object()) << daemon.log();
  const nlohmann::json& lat = h["latency"];
  ASSERT_GT(lat["frames"].get<int>(), 0) << h.dump();
  EXPECT_GT(h["frames_partial"].get<int>(), 0) << h.dump();
  const char* stages[] = {"handed_over", "decoded", "detected", "control_tick", "state_published"};
  for (const char* fig : {"p50_ms", "p99_ms", "max_ms"}) {
    double last = 0;
    for (const char* s : stages) {
      ASSERT_TRUE(lat["from_capture"].contains(s)) << s;
      const double v = lat["from_capture"][s][fig].get<double>();
      EXPECT_GE(v, last) << s << " " << fig << ": " << lat.dump();
      last = v;
    }
    EXPECT_GT(last, 0) << fig;
    const double own = lat["daemon"][fig].get<double>();
    EXPECT_GT(own, 0) << fig;
    EXPECT_LE(own, lat["from_capture"]["state_published"][fig].get<double>()) << fig;
    EXPECT_GT(lat["source"][fig].get<double>(), 0) << fig << ": the simulator says when a frame was ready";
    EXPECT_LE(lat["source"][fig].get<double>(), lat["from_capture"]["handed_over"][fig].get<double>()) << fig;
  }
  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(20), std::optional<int>(0)) << daemon.log();
}

}  // namespace
}  // namespace cdpr::test
