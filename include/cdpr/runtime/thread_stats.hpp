// Loop statistics of one daemon thread, written by that thread and read (and reset) once per
// health period by the lcm thread: loop count, mean and max work time, overruns against the
// loop's nominal period. Relaxed atomics: the numbers are statistics, not synchronisation.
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
};

class ThreadStats {
 public:
  /// `period_s`: the loop's nominal period (0 for event-driven loops: no overruns counted).
  explicit ThreadStats(double period_s = 0) : period_s_(period_s) {}

  void record(double work_s) {
    loops_.fetch_add(1, std::memory_order_relaxed);
    const auto ns = static_cast<std::uint64_t>(work_s > 0 ? work_s * 1e9 : 0);
    sum_ns_.fetch_add(ns, std::memory_order_relaxed);
    if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
    if (period_s_ > 0 && work_s > period_s_) overruns_.fetch_add(1, std::memory_order_relaxed);
  }
  void count_overrun() { overruns_.fetch_add(1, std::memory_order_relaxed); }

  /// The statistics since the last take().
  ThreadStatsSnapshot take() {
    ThreadStatsSnapshot s;
    s.loops = loops_.exchange(0, std::memory_order_relaxed);
    s.overruns = overruns_.exchange(0, std::memory_order_relaxed);
    const std::uint64_t sum = sum_ns_.exchange(0, std::memory_order_relaxed);
    s.max_s = static_cast<double>(max_ns_.exchange(0, std::memory_order_relaxed)) * 1e-9;
    s.mean_s = s.loops > 0 ? static_cast<double>(sum) * 1e-9 / static_cast<double>(s.loops) : 0;
    s.period_s = period_s_;
    return s;
  }
  double period_s() const { return period_s_; }

 private:
  double period_s_;
  std::atomic<std::uint64_t> loops_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> sum_ns_{0};
  std::atomic<std::uint64_t> max_ns_{0};
};

}  // namespace cdpr::runtime
