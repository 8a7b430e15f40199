// The fixed-rate loop's bookkeeping (timing itself is measured by bench/loop_timing_bench, never
// asserted here): ticks count, deadlines are absolute (a slow tick is an overrun and the missed
// deadlines are skipped, not bunched), percentiles come from the histogram.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "cdpr/runtime/fixed_rate_loop.hpp"

namespace cdpr::runtime {
namespace {

TEST(FixedRateLoop, RunsTheBodyUntilItSaysStop) {
  FixedRateLoop loop(1000.0);
  std::atomic<bool> stop{false};
  int n = 0;
  loop.run(stop, [&] { return ++n < 25; });
  EXPECT_EQ(n, 25);
  EXPECT_EQ(loop.stats().ticks, 25u);
  EXPECT_DOUBLE_EQ(loop.period_s(), 0.001);
  std::uint64_t total = 0;
  for (auto c : loop.stats().late_hist_us) total += c;
  EXPECT_EQ(total, 25u);
  EXPECT_GE(loop.stats().max_late_s, loop.stats().mean_late_s);
}

TEST(FixedRateLoop, ASlowTickIsAnOverrunAndMissedDeadlinesAreSkipped) {
  FixedRateLoop loop(1000.0);
  loop.wait_next();
  loop.work_done();
  loop.wait_next();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // 5 periods of work
  loop.work_done();
  EXPECT_EQ(loop.stats().overruns, 1u);
  EXPECT_GE(loop.stats().skipped_ticks, 4u);
  EXPECT_GE(loop.stats().max_work_s, 0.005);
}

TEST(FixedRateLoop, PercentilesFollowTheHistogram) {
  LoopStats s;
  for (int i = 0; i < 90; ++i) ++s.late_hist_us[10];
  for (int i = 0; i < 10; ++i) ++s.late_hist_us[500];
  EXPECT_NEAR(s.late_percentile_s(50), 10.5e-6, 1e-9);
  EXPECT_NEAR(s.late_percentile_s(90), 10.5e-6, 1e-9);
  EXPECT_NEAR(s.late_percentile_s(99), 500.5e-6, 1e-9);
  EXPECT_EQ(LoopStats{}.late_percentile_s(99), 0.0);
}

}  // namespace
}  // namespace cdpr::runtime
