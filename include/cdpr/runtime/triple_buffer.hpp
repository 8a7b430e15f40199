// Triple buffer: one writer publishes values, one reader always gets the newest complete one
// (the vision -> control "latest measurement" of DESIGN.md). The writer never blocks or waits
// for the reader, the reader never sees a half-written value, and neither allocates: three
// slots are owned from the start and swapped by index through one atomic byte.
// Every publish() bumps a generation counter stored with the value, so the reader can tell a
// new measurement from the one it already used.
// Threads: exactly one writer (write_slot/publish), exactly one reader (update/read).
#pragma once

#include <atomic>
#include <cstdint>

#include "cdpr/runtime/cache_line.hpp"

namespace cdpr::runtime {

template <class T>
class TripleBuffer {
 public:
  struct Snapshot {
    const T* value;          ///< the newest published value (or the initial one)
    std::uint64_t generation;  ///< 0 before the first publish, then 1, 2, ...
  };

  TripleBuffer() = default;
  explicit TripleBuffer(const T& initial) : slots_{Slot{initial, 0}, Slot{initial, 0}, Slot{initial, 0}} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  /// Writer: the slot to fill (its old content is some earlier value).
  T& write_slot() noexcept { return slots_[back_].value; }
  /// Writer: makes write_slot()'s content the newest value; returns its generation.
  std::uint64_t publish() noexcept {
    slots_[back_].generation = ++generation_;
    // acq_rel: release our writes to the slot, acquire the reader's release of the slot we get back.
    back_ = static_cast<std::uint8_t>(middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                                       std::memory_order_acq_rel) & kIndex);
    return generation_;
  }
  /// Writer: copies `v` in and publishes it.
  std::uint64_t publish(const T& v) noexcept {
    write_slot() = v;
    return publish();
  }

  /// Reader: takes the newest value if one was published since the last call; true if so.
  bool update() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    front_ = static_cast<std::uint8_t>(middle_.exchange(front_, std::memory_order_acq_rel) & kIndex);
    return true;
  }
  /// Reader: update() then the value held (valid until the next read()/update()).
  Snapshot read() noexcept {
    update();
    return Snapshot{&slots_[front_].value, slots_[front_].generation};
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  struct alignas(kCacheLine_bytes) Slot {
    T value{};
    std::uint64_t generation = 0;
  };

  Slot slots_[3];
  alignas(kCacheLine_bytes) std::atomic<std::uint8_t> middle_{1};
  alignas(kCacheLine_bytes) std::uint8_t back_ = 0;  // writer only
  std::uint64_t generation_ = 0;                     // writer only
  alignas(kCacheLine_bytes) std::uint8_t front_ = 2;  // reader only
};

}  // namespace cdpr::runtime
