// Bounded single-producer single-consumer queue for any movable T (motion segments, telemetry,
// commands). The rigtorp/SPSCQueue design: one slot kept free, acquire/release on the two
// indices, each side caches the other's index so the common case touches no shared line, and
// the indices and slots are padded to cache lines. Storage is allocated once in the
// constructor; push/pop never allocate (T's own copy may, so use plain structs on hot paths).
// Threads: exactly one thread calls try_push/try_emplace, exactly one calls try_pop/front/pop;
// size()/empty()/capacity() may be called from either (size is a snapshot).
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <new>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "cdpr/runtime/cache_line.hpp"

namespace cdpr::runtime {

template <class T>
class SpscQueue {
 public:
  /// `capacity` items can be queued (any value >= 1; not required to be a power of two).
  explicit SpscQueue(std::size_t capacity)
      : slots_count_(checked(capacity) + 1),
        alloc_(std::allocator<Slot>().allocate(slots_count_ + 2 * kPad)),
        slots_(alloc_ + kPad) {}
  ~SpscQueue() {
    while (front() != nullptr) pop();
    std::allocator<Slot>().deallocate(alloc_, slots_count_ + 2 * kPad);
  }
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  /// Producer: constructs an item in place; false (nothing done) when the queue is full.
  template <class... Args>
  bool try_emplace(Args&&... args) noexcept(std::is_nothrow_constructible_v<T, Args&&...>) {
    const std::size_t w = write_.load(std::memory_order_relaxed);
    const std::size_t next = w + 1 == slots_count_ ? 0 : w + 1;
    if (next == read_cache_) {
      read_cache_ = read_.load(std::memory_order_acquire);
      if (next == read_cache_) return false;
    }
    ::new (static_cast<void*>(&slots_[w].storage)) T(std::forward<Args>(args)...);
    write_.store(next, std::memory_order_release);
    return true;
  }
  bool try_push(const T& v) noexcept(std::is_nothrow_copy_constructible_v<T>) { return try_emplace(v); }
  bool try_push(T&& v) noexcept(std::is_nothrow_move_constructible_v<T>) { return try_emplace(std::move(v)); }

  /// Consumer: the oldest item, or nullptr when empty. Valid until pop().
  T* front() noexcept {
    const std::size_t r = read_.load(std::memory_order_relaxed);
    if (r == write_cache_) {
      write_cache_ = write_.load(std::memory_order_acquire);
      if (r == write_cache_) return nullptr;
    }
    return std::launder(reinterpret_cast<T*>(&slots_[r].storage));
  }
  /// Consumer: removes the oldest item; only after front() returned non-null.
  void pop() noexcept {
    const std::size_t r = read_.load(std::memory_order_relaxed);
    std::launder(reinterpret_cast<T*>(&slots_[r].storage))->~T();
    read_.store(r + 1 == slots_count_ ? 0 : r + 1, std::memory_order_release);
  }
  /// Consumer: moves the oldest item into `out`; false when empty.
  bool try_pop(T& out) noexcept(std::is_nothrow_move_assignable_v<T>) {
    T* f = front();
    if (f == nullptr) return false;
    out = std::move(*f);
    pop();
    return true;
  }

  std::size_t size() const noexcept {
    const std::ptrdiff_t d = static_cast<std::ptrdiff_t>(write_.load(std::memory_order_acquire)) -
                             static_cast<std::ptrdiff_t>(read_.load(std::memory_order_acquire));
    return static_cast<std::size_t>(d < 0 ? d + static_cast<std::ptrdiff_t>(slots_count_) : d);
  }
  bool empty() const noexcept { return size() == 0; }
  std::size_t capacity() const noexcept { return slots_count_ - 1; }

 private:
  struct Slot {
    alignas(T) unsigned char storage[sizeof(T)];
  };
  // Padding slots before and after the array keep neighbouring heap objects off the lines the
  // two threads touch (rigtorp's kPadding).
  static constexpr std::size_t kPad = (kCacheLine_bytes - 1) / sizeof(Slot) + 1;
  static std::size_t checked(std::size_t capacity) {
    if (capacity < 1) throw std::invalid_argument("SpscQueue capacity must be at least 1");
    return capacity;
  }

  const std::size_t slots_count_;
  Slot* const alloc_;
  Slot* const slots_;
  alignas(kCacheLine_bytes) std::atomic<std::size_t> write_{0};
  std::size_t read_cache_ = 0;  // producer's view of read_
  alignas(kCacheLine_bytes) std::atomic<std::size_t> read_{0};
  std::size_t write_cache_ = 0;  // consumer's view of write_
  char pad_[kCacheLine_bytes - sizeof(std::size_t)] = {};
};

}  // namespace cdpr::runtime
