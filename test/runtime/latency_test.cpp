// The latency breakdown's statistic (nearest-rank percentiles) on known data, and the matching
// of frames with the first state message that carried them.
#include "cdpr/runtime/latency.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

namespace cdpr::runtime {
namespace {

TEST(LatencyPercentile, NearestRankOnKnownData) {
  std::vector<double> v(10);
  std::iota(v.begin(), v.end(), 1.0);  // 1..10
  std::shuffle(v.begin(), v.end(), std::mt19937(4));
  EXPECT_EQ(percentile(v, 50), 5.0);
  EXPECT_EQ(percentile(v, 99), 10.0);
  EXPECT_EQ(percentile(v, 100), 10.0);
  EXPECT_EQ(percentile(v, 10), 1.0);
  EXPECT_EQ(percentile(v, 11), 2.0);
  std::vector<double> h(1000);
  std::iota(h.begin(), h.end(), 1.0);  // 1..1000
  std::shuffle(h.begin(), h.end(), std::mt19937(5));
  EXPECT_EQ(percentile(h, 99), 990.0);
  EXPECT_EQ(percentile(h, 50), 500.0);
  std::vector<double> one{7.5};
  EXPECT_EQ(percentile(one, 50), 7.5);
  EXPECT_EQ(percentile(one, 99), 7.5);
  EXPECT_EQ(percentile(std::span<double>(), 50), 0.0);
}

FrameTimes frame(std::uint64_t gen, std::int64_t capture_ns, std::int64_t step_ns) {
  FrameTimes t;
  t.generation = gen;
  t.capture_ns = capture_ns;
  t.ready_ns = capture_ns + step_ns;
  t.handed_ns = capture_ns + 2 * step_ns;
  t.decoded_ns = capture_ns + 3 * step_ns;
  t.detected_ns = capture_ns + 4 * step_ns;
  return t;
}

TEST(LatencyBreakdown, StagesFromCaptureDaemonPartAndSourcePart) {
  LatencyBreakdown b;
  // Frames 1..100: stage k of frame g ends k * g us after its capture.
  for (std::uint64_t g = 1; g <= 100; ++g) {
    const std::int64_t c = 1'000'000'000 + static_cast<std::int64_t>(g) * 33'000'000;
    const std::int64_t step = static_cast<std::int64_t>(g) * 1000;
    b.add_frame(frame(g, c, step));
    b.state_published(g, c + 5 * step, c + 6 * step);
    b.state_published(g, c + 50 * step, c + 60 * step);  // a later state with the same frame: ignored
  }
  b.state_published(12345, 0, 0);  // unknown: ignored
  const LatencyBreakdown::Period p = b.take();
  ASSERT_EQ(p.frames, 100u);
  // Stage k (handed = 2 steps ... published = 6 steps) of frame g is (k + 2) g us: p50 at g = 50.
  for (std::size_t k = 0; k < LatencyBreakdown::kStages; ++k) {
    const double per_g_ms = static_cast<double>(k + 2) * 1e-3;
    EXPECT_DOUBLE_EQ(p.stages[k].p50_ms, 50 * per_g_ms) << k;
    EXPECT_DOUBLE_EQ(p.stages[k].p99_ms, 99 * per_g_ms) << k;
    EXPECT_DOUBLE_EQ(p.stages[k].max_ms, 100 * per_g_ms) << k;
    if (k > 0) {
      EXPECT_GE(p.stages[k].p50_ms, p.stages[k - 1].p50_ms);
    }
  }
  EXPECT_DOUBLE_EQ(p.daemon.p50_ms, 50 * 4e-3);  // handed (2 steps) -> published (6 steps)
  EXPECT_DOUBLE_EQ(p.daemon.max_ms, 100 * 4e-3);
  EXPECT_DOUBLE_EQ(p.source.p50_ms, 50 * 1e-3);
  EXPECT_DOUBLE_EQ(p.source.p99_ms, 99 * 1e-3);
  const LatencyBreakdown::Period next = b.take();  // a new period
  EXPECT_EQ(next.frames, 0u);
  EXPECT_EQ(next.daemon.max_ms, 0.0);
}

TEST(LatencyBreakdown, ASourceWithoutReadyTimesReportsNoSourcePart) {
  LatencyBreakdown b;
  FrameTimes t = frame(1, 1'000'000, 1000);
  t.ready_ns = 0;
  b.add_frame(t);
  b.state_published(1, 1'006'000, 1'007'000);
  const LatencyBreakdown::Period p = b.take();
  EXPECT_EQ(p.frames, 1u);
  EXPECT_EQ(p.source.max_ms, 0.0);
  EXPECT_DOUBLE_EQ(p.stages[4].max_ms, 7e-3);  // published 7 us after the capture
}

}  // namespace
}  // namespace cdpr::runtime
