// Bounded single-producer single-consumer ring of small trivially copyable values (frame
// handles, indices) that can also drop its oldest item instead of refusing a new one: the
// capture -> vision ring of DESIGN.md, where a slow consumer must see the newest frames and
// every frame that was overwritten is counted and handed back to the producer (to return its
// pooled buffer).
//
// Design: indices are monotonically increasing 64-bit counters (no wrap-around, no ABA); the
// consumer claims an item by CAS on the read index, so the producer may also advance it to drop
// the oldest item; slots are std::atomic<T> so a consumer that reads a slot being overwritten
// reads a whole value whose claim then fails, never a torn one. Each side caches the other's
// index; the indices sit on separate cache lines. Capacity is any value >= 1.
// Threads: exactly one producer (try_push, push_drop_oldest), one consumer (try_pop);
// size()/drops() from any thread.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <type_traits>

#include "cdpr/runtime/cache_line.hpp"

namespace cdpr::runtime {

template <class T>
  requires(std::is_trivially_copyable_v<T> && std::atomic<T>::is_always_lock_free)
class SpscRing {
 public:
  explicit SpscRing(std::size_t capacity) : capacity_(capacity), slots_(new std::atomic<T>[capacity]) {
    if (capacity < 1) throw std::invalid_argument("SpscRing capacity must be at least 1");
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer: appends `v`; false (nothing done) when full.
  bool try_push(T v) noexcept {
    const std::uint64_t w = write_.load(std::memory_order_relaxed);
    if (w - read_cache_ >= capacity_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      if (w - read_cache_ >= capacity_) return false;
    }
    publish(w, v);
    return true;
  }

  /// Producer: appends `v`; when full, first removes the oldest item, counts it in drops() and
  /// returns it (so its owner can recycle it). nullopt when nothing was dropped.
  std::optional<T> push_drop_oldest(T v) noexcept {
    const std::uint64_t w = write_.load(std::memory_order_relaxed);
    std::optional<T> dropped;
    if (w - read_cache_ >= capacity_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      while (w - read_cache_ >= capacity_) {
        std::uint64_t r = read_cache_;
        const T oldest = slots_[r % capacity_].load(std::memory_order_relaxed);
        // Success: the consumer can no longer claim index r, the item is ours. Failure: the
        // consumer took it first, r now holds the new read index and the ring has room.
        if (read_.compare_exchange_strong(r, r + 1, std::memory_order_acq_rel, std::memory_order_acquire)) {
          read_cache_ = r + 1;
          dropped = oldest;
          drops_.fetch_add(1, std::memory_order_relaxed);
        } else {
          read_cache_ = r;
        }
      }
    }
    publish(w, v);
    return dropped;
  }

  /// Consumer: the oldest item, or nullopt when empty.
  std::optional<T> try_pop() noexcept {
    std::uint64_t r = read_.load(std::memory_order_acquire);
    for (;;) {
      // >=, not ==: a drop by the producer can move the read index past our cached write index.
      if (r >= write_cache_) {
        write_cache_ = write_.load(std::memory_order_acquire);
        if (r >= write_cache_) return std::nullopt;
      }
      const T v = slots_[r % capacity_].load(std::memory_order_relaxed);
      // Fails only when the producer dropped item r meanwhile (v may then be a newer value
      // written into the same slot); r is reloaded and we try the next one.
      if (read_.compare_exchange_strong(r, r + 1, std::memory_order_acq_rel, std::memory_order_acquire)) {
        return v;
      }
    }
  }

  /// Items queued now (a snapshot).
  std::size_t size() const noexcept {
    const std::uint64_t r = read_.load(std::memory_order_acquire);
    const std::uint64_t w = write_.load(std::memory_order_acquire);
    return w > r ? static_cast<std::size_t>(w - r) : 0;
  }
  std::size_t capacity() const noexcept { return capacity_; }
  /// Items removed by push_drop_oldest() so far.
  std::uint64_t drops() const noexcept { return drops_.load(std::memory_order_relaxed); }
  /// Items ever pushed (a snapshot).
  std::uint64_t pushed() const noexcept { return write_.load(std::memory_order_relaxed); }

 private:
  void publish(std::uint64_t w, T v) noexcept {
    slots_[w % capacity_].store(v, std::memory_order_relaxed);
    write_.store(w + 1, std::memory_order_release);
  }

  const std::size_t capacity_;
  const std::unique_ptr<std::atomic<T>[]> slots_;
  alignas(kCacheLine_bytes) std::atomic<std::uint64_t> write_{0};
  std::uint64_t read_cache_ = 0;  // producer's view of read_
  std::atomic<std::uint64_t> drops_{0};
  alignas(kCacheLine_bytes) std::atomic<std::uint64_t> read_{0};
  std::uint64_t write_cache_ = 0;  // consumer's view of write_
  alignas(kCacheLine_bytes) char pad_[1] = {};
};

}  // namespace cdpr::runtime
