// Control-loop timing at 500 Hz: FixedRateLoop (absolute clock_nanosleep deadlines) against the
// baseline a naive loop uses (work, then a relative sleep of one period). Each run is 1000 ticks
// (2 s) with a simulated tick body of 0 or 200 us of work. Counters (microseconds):
//   period_p50/p99/p999/max: |actual period - 2000 us| per tick (period jitter)
//   drift_us: how far the last tick is from its slot on the start + k * period grid (ticks the
//             absolute loop skipped after an overrun count as slots); achieved_hz: ticks per second
// Timing is measured here, never asserted in tests.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <vector>

#include "cdpr/io/frame_source.hpp"
#include "cdpr/runtime/fixed_rate_loop.hpp"

namespace {

constexpr double kRateHz = 500.0;
constexpr int kTicks = 1000;
constexpr std::int64_t kPeriodNs = 2'000'000;

void busy_work(std::int64_t ns) {
  const std::int64_t end = cdpr::io::monotonic_now_ns() + ns;
  while (cdpr::io::monotonic_now_ns() < end) {
  }
}

void report(benchmark::State& state, std::vector<std::int64_t>& wake_ns, std::uint64_t skipped) {
  std::vector<double> err;
  err.reserve(wake_ns.size());
  for (std::size_t i = 1; i < wake_ns.size(); ++i) {
    err.push_back(std::abs(static_cast<double>(wake_ns[i] - wake_ns[i - 1] - kPeriodNs)) * 1e-3);
  }
  std::sort(err.begin(), err.end());
  auto pct = [&](double p) { return err[static_cast<std::size_t>(p / 100.0 * static_cast<double>(err.size() - 1))]; };
  state.counters["period_p50_us"] = pct(50);
  state.counters["period_p99_us"] = pct(99);
  state.counters["period_p999_us"] = pct(99.9);
  state.counters["period_max_us"] = err.back();
  const double slots = static_cast<double>(wake_ns.size() - 1 + skipped);
  const double ideal_last = static_cast<double>(wake_ns.front()) + slots * kPeriodNs;
  state.counters["drift_us"] = (static_cast<double>(wake_ns.back()) - ideal_last) * 1e-3;
  state.counters["achieved_hz"] =
      static_cast<double>(wake_ns.size() - 1) / (static_cast<double>(wake_ns.back() - wake_ns.front()) * 1e-9);
  state.counters["skipped"] = static_cast<double>(skipped);
}

void BM_FixedRateLoopAbsolute(benchmark::State& state) {
  const std::int64_t work_ns = state.range(0) * 1000;
  std::vector<std::int64_t> wake;
  wake.reserve(kTicks);
  cdpr::runtime::LoopStats last;
  for (auto _ : state) {
    wake.clear();
    cdpr::runtime::FixedRateLoop loop(kRateHz);
    for (int i = 0; i < kTicks; ++i) {
      loop.wait_next();
      wake.push_back(cdpr::io::monotonic_now_ns());
      busy_work(work_ns);
      loop.work_done();
    }
    last = loop.stats();
  }
  report(state, wake, last.skipped_ticks);
  state.counters["late_p99_us"] = last.late_percentile_s(99) * 1e6;
  state.counters["overruns"] = static_cast<double>(last.overruns);
}

void BM_RelativeSleepBaseline(benchmark::State& state) {
  const std::int64_t work_ns = state.range(0) * 1000;
  std::vector<std::int64_t> wake;
  wake.reserve(kTicks);
  for (auto _ : state) {
    wake.clear();
    for (int i = 0; i < kTicks; ++i) {
      wake.push_back(cdpr::io::monotonic_now_ns());
      busy_work(work_ns);
      timespec ts{0, static_cast<long>(kPeriodNs)};
      nanosleep(&ts, nullptr);  // the naive loop: sleep one period after the work
    }
  }
  report(state, wake, 0);
}

BENCHMARK(BM_FixedRateLoopAbsolute)->Arg(0)->Arg(200)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RelativeSleepBaseline)->Arg(0)->Arg(200)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
