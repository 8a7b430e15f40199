// Loop statistics of one daemon thread, written by that thread and read once per health period
// by the lcm thread: loop count, mean and max work time and overruns since the last read (the
// window), plus the overruns and the longest loop since the start, which no read resets (a
// client that samples the health now and then would otherwise miss what happened in between).
// Relaxed atomics: the numbers are statistics, not synchronisation.
// Threads: record() from the owning thread only; take() from one reader thread.
#pragma once

#include <atomic>
#include <cstdint>

namespace cdpr::runtime {

struct ThreadStatsSnapshot {
  std::uint64_t loops = 0;
  std::uint64_t overruns = 0;
  double mean_s = 0;
  double max_s = 0;
  double period_s = 0;
  std::uint64_t overruns_total = 0;  ///< since the start, not reset by take()
  double max_total_s = 0;            ///< since the start, not reset by take()
};

class ThreadStats {
 public:
  /// `period_s`: the loop's nominal period (0 for event-driven loops: no overruns counted).
  explicit ThreadStats(double period_s = 0) : period_s_(period_s) {}

  /// A loop of `work_s` that knows no deadline of its own: an overrun when it worked longer
  /// than the period.
  void record(double work_s) { record(work_s, period_s_ > 0 && work_s > period_s_); }
  /// A loop of `work_s` whose fixed-rate loop told whether it missed its deadline
  /// (FixedRateLoop::work_done(): a late wake-up counts too, which the work time cannot show).
  void record(double work_s, bool overran) {
    loops_.fetch_add(1, std::memory_order_relaxed);
    const auto ns = static_cast<std::uint64_t>(work_s > 0 ? work_s * 1e9 : 0);
    sum_ns_.fetch_add(ns, std::memory_order_relaxed);
    if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
    if (ns > max_total_ns_.load(std::memory_order_relaxed)) max_total_ns_.store(ns, std::memory_order_relaxed);
    if (overran) count_overrun();
  }
  void count_overrun() {
    overruns_.fetch_add(1, std::memory_order_relaxed);
    overruns_total_.fetch_add(1, std::memory_order_relaxed);
  }

  /// The statistics since the last take(), and the totals since the start.
  ThreadStatsSnapshot take() {
    ThreadStatsSnapshot s;
    s.loops = loops_.exchange(0, std::memory_order_relaxed);
    s.overruns = overruns_.exchange(0, std::memory_order_relaxed);
    const std::uint64_t sum = sum_ns_.exchange(0, std::memory_order_relaxed);
    s.max_s = static_cast<double>(max_ns_.exchange(0, std::memory_order_relaxed)) * 1e-9;
    s.mean_s = s.loops > 0 ? static_cast<double>(sum) * 1e-9 / static_cast<double>(s.loops) : 0;
    s.period_s = period_s_;
    s.overruns_total = overruns_total_.load(std::memory_order_relaxed);
    s.max_total_s = static_cast<double>(max_total_ns_.load(std::memory_order_relaxed)) * 1e-9;
    return s;
  }
  double period_s() const { return period_s_; }

 private:
  double period_s_;
  std::atomic<std::uint64_t> loops_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> sum_ns_{0};
  std::atomic<std::uint64_t> max_ns_{0};
  std::atomic<std::uint64_t> overruns_total_{0};
  std::atomic<std::uint64_t> max_total_ns_{0};
};

}  // namespace cdpr::runtime
