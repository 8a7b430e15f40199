// The fixed-rate loop's bookkeeping (timing itself is measured by bench/loop_timing_bench, never
// asserted here): ticks count, deadlines are absolute (a slow tick or a late wake-up is an
// overrun and the missed deadlines are skipped, not bunched), percentiles come from the
// histogram; the daemon's per-thread statistics keep their totals across the health reads.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "cdpr/runtime/fixed_rate_loop.hpp"
#include "cdpr/runtime/thread_stats.hpp"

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
  EXPECT_TRUE(loop.work_done());
  EXPECT_EQ(loop.stats().overruns, 1u);
  EXPECT_GE(loop.stats().skipped_ticks, 4u);
  EXPECT_GE(loop.stats().max_work_s, 0.005);
}

TEST(FixedRateLoop, ALateWakeUpIsAnOverrunThoughItsWorkIsShort) {
  // A thread preempted past its next deadline: the work after the wake-up is short, so only the
  // loop, which knows the deadline, can tell (a work-time check would call it in time).
  FixedRateLoop loop(1000.0);
  loop.wait_next();
  loop.work_done();
  std::this_thread::sleep_for(std::chrono::milliseconds(3));  // not running between the ticks
  loop.wait_next();                                           // due 2 ms ago: returns at once
  EXPECT_TRUE(loop.work_done());
}

TEST(ThreadStats, OverrunsAndTheLongestLoopAreKeptSinceTheStartAcrossReads) {
  ThreadStats stats(0.002);
  stats.record(10e-6, false);
  stats.record(5e-3);         // worked past the period: an overrun
  stats.record(20e-6, true);  // its loop said it missed the deadline (a late wake-up)
  ThreadStatsSnapshot s = stats.take();
  EXPECT_EQ(s.loops, 3u);
  EXPECT_EQ(s.overruns, 2u);
  EXPECT_EQ(s.overruns_total, 2u);
  EXPECT_NEAR(s.max_s, 5e-3, 1e-9);
  EXPECT_NEAR(s.max_total_s, 5e-3, 1e-9);
  EXPECT_DOUBLE_EQ(s.period_s, 0.002);

  stats.record(30e-6, false);
  s = stats.take();  // the window starts again, the totals do not
  EXPECT_EQ(s.loops, 1u);
  EXPECT_EQ(s.overruns, 0u);
  EXPECT_NEAR(s.max_s, 30e-6, 1e-9);  // measured, not rounded away: tens of microseconds
  EXPECT_EQ(s.overruns_total, 2u);
  EXPECT_NEAR(s.max_total_s, 5e-3, 1e-9);

  ThreadStats events;  // event-driven (no period): long work is no overrun
  events.record(1.0);
  EXPECT_EQ(events.take().overruns_total, 0u);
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
