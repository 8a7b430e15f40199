// A fixed-rate loop on CLOCK_MONOTONIC with absolute clock_nanosleep deadlines (no drift: the
// n-th tick is due at start + n * period, however long each tick took), measuring its own
// wake-up lateness ("period jitter") and overruns. Reusable by every loop of the daemon
// (control, link, health) and the blocking motion run (runtime/motion_run.hpp). Statistics live in a fixed histogram: no allocation per tick.
// Threads: one loop per thread; stats() from that thread (copy it out for others).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace cdpr::runtime {

struct LoopStats {
  double rate_hz = 0;
  std::uint64_t ticks = 0;
  /// Ticks whose work ran past the next deadline; the missed deadlines are skipped, not bunched.
  std::uint64_t overruns = 0;
  std::uint64_t skipped_ticks = 0;
  double max_late_s = 0;    ///< largest wake-up lateness
  double mean_late_s = 0;
  double max_work_s = 0;    ///< longest tick body
  /// Wake-up lateness percentile (0..100) from the histogram (1 us bins up to 20 ms).
  double late_percentile_s(double pct) const;

  static constexpr int kBins = 20000;
  std::array<std::uint32_t, kBins + 1> late_hist_us{};  ///< last bin: 20 ms and more
  double late_sum_s = 0;
};

class FixedRateLoop {
 public:
  explicit FixedRateLoop(double rate_hz);

  /// Sleeps until the next deadline (absolute), then returns the tick number. The first call
  /// starts the clock and returns at once.
  std::uint64_t wait_next();
  /// Call at the end of a tick's work: records the work time and overruns, and skips the
  /// deadlines already missed (without it a late tick is followed by back-to-back catch-up
  /// ticks). Returns whether this tick overran: it ended past the next tick's deadline, from a
  /// late wake-up or from long work.
  bool work_done();
  /// Runs body() once per period until `stop` becomes true or body() returns false.
  template <class F>
  void run(const std::atomic<bool>& stop, F&& body) {
    while (!stop.load(std::memory_order_relaxed)) {
      wait_next();
      const bool more = body();
      work_done();
      if (!more) break;
    }
  }

  double period_s() const { return static_cast<double>(period_ns_) * 1e-9; }
  const LoopStats& stats() const { return stats_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_ = -1;
  std::int64_t woke_ns_ = 0;
  LoopStats stats_;
};

}  // namespace cdpr::runtime
