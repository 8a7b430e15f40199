// Item throughput between two threads: the lock-free SpscQueue and SpscRing (runtime/) against
// the baseline a first version would use, a std::mutex around a std::deque. One producer
// (the benchmark thread) and one consumer thread; items/s counts items that reached the
// consumer. The two-thread figures need two idle cores (on a loaded machine they measure the
// scheduler); the *_OneThread variants push a batch then pop it on one thread, the cost of the
// operations themselves, stable on any machine. Run: build-*/bench/spsc_queue_bench
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/runtime/spsc_ring.hpp"

namespace {

constexpr std::size_t kCapacity = 1024;
constexpr std::uint64_t kBatch = 1 << 16;  // items per benchmark iteration

class MutexDeque {
 public:
  bool try_push(std::uint64_t v) {
    std::lock_guard lock(m_);
    if (q_.size() >= kCapacity) return false;
    q_.push_back(v);
    return true;
  }
  bool try_pop(std::uint64_t& v) {
    std::lock_guard lock(m_);
    if (q_.empty()) return false;
    v = q_.front();
    q_.pop_front();
    return true;
  }

 private:
  std::mutex m_;
  std::deque<std::uint64_t> q_;
};

template <class Push, class Pop>
void run(benchmark::State& state, Push push, Pop pop) {
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> consumed{0};
  std::thread consumer([&] {
    std::uint64_t n = 0, sum = 0, v = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      if (pop(v)) {
        sum += v;
        ++n;
        consumed.store(n, std::memory_order_release);
      }
    }
    benchmark::DoNotOptimize(sum);
  });
  std::uint64_t produced = 0;
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < kBatch; ++i) {
      while (!push(produced)) {
      }
      ++produced;
    }
    while (consumed.load(std::memory_order_acquire) < produced) {
    }
  }
  stop = true;
  consumer.join();
  state.SetItemsProcessed(static_cast<std::int64_t>(produced));
}

void BM_SpscQueue(benchmark::State& state) {
  cdpr::runtime::SpscQueue<std::uint64_t> q(kCapacity);
  run(state, [&](std::uint64_t v) { return q.try_push(v); }, [&](std::uint64_t& v) { return q.try_pop(v); });
}

void BM_SpscRing(benchmark::State& state) {
  cdpr::runtime::SpscRing<std::uint64_t> q(kCapacity);
  run(state, [&](std::uint64_t v) { return q.try_push(v); },
      [&](std::uint64_t& v) {
        auto r = q.try_pop();
        if (r) v = *r;
        return r.has_value();
      });
}

void BM_MutexDeque_baseline(benchmark::State& state) {
  MutexDeque q;
  run(state, [&](std::uint64_t v) { return q.try_push(v); }, [&](std::uint64_t& v) { return q.try_pop(v); });
}

template <class Push, class Pop>
void run_one_thread(benchmark::State& state, Push push, Pop pop) {
  std::uint64_t n = 0, sum = 0, v = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < kCapacity; ++i) push(n++);
    for (std::size_t i = 0; i < kCapacity; ++i) {
      pop(v);
      sum += v;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}

void BM_SpscQueue_OneThread(benchmark::State& state) {
  cdpr::runtime::SpscQueue<std::uint64_t> q(kCapacity);
  run_one_thread(state, [&](std::uint64_t v) { return q.try_push(v); }, [&](std::uint64_t& v) { return q.try_pop(v); });
}

void BM_SpscRing_OneThread(benchmark::State& state) {
  cdpr::runtime::SpscRing<std::uint64_t> q(kCapacity);
  run_one_thread(state, [&](std::uint64_t v) { return q.try_push(v); },
                 [&](std::uint64_t& v) {
                   auto r = q.try_pop();
                   if (r) v = *r;
                   return r.has_value();
                 });
}

void BM_SpscRingDropOldest_OneThread(benchmark::State& state) {
  // The capture ring's case: the ring is always full, every push drops and returns the oldest.
  cdpr::runtime::SpscRing<std::uint64_t> q(8);
  std::uint64_t n = 0, sum = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < kCapacity; ++i) {
      if (auto d = q.push_drop_oldest(n++)) sum += *d;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(static_cast<std::int64_t>(n));
}

void BM_MutexDeque_OneThread_baseline(benchmark::State& state) {
  MutexDeque q;
  run_one_thread(state, [&](std::uint64_t v) { return q.try_push(v); }, [&](std::uint64_t& v) { return q.try_pop(v); });
}

BENCHMARK(BM_SpscQueue_OneThread);
BENCHMARK(BM_SpscRing_OneThread);
BENCHMARK(BM_SpscRingDropOldest_OneThread);
BENCHMARK(BM_MutexDeque_OneThread_baseline);
BENCHMARK(BM_SpscQueue)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_SpscRing)->UseRealTime()->MinTime(0.5);
BENCHMARK(BM_MutexDeque_baseline)->UseRealTime()->MinTime(0.5);

}  // namespace
