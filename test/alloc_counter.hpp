// Counts heap allocations while a test holds an AllocationGate open: the proof of "no heap
// allocation per frame / per tick once warmed up" (DESIGN.md). It replaces the global operator
// new and delete, so include it in exactly one file of a test binary.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

// operator new below is malloc and delete is free, on purpose; GCC 12 cannot see through the
// replacement when it inlines a std::vector's destructor and calls the pair mismatched.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace cdpr::test::alloc_detail {
inline std::atomic<bool> counting{false};
inline std::atomic<long> allocations{0};
}  // namespace cdpr::test::alloc_detail

void* operator new(std::size_t n) {
  using namespace cdpr::test::alloc_detail;
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace cdpr::test {

/// Counts every allocation (on any thread) from construction to count()/destruction.
class AllocationGate {
 public:
  AllocationGate() {
    alloc_detail::allocations = 0;
    alloc_detail::counting = true;
  }
  ~AllocationGate() { alloc_detail::counting = false; }
  AllocationGate(const AllocationGate&) = delete;
  AllocationGate& operator=(const AllocationGate&) = delete;
  long count() const { return alloc_detail::allocations.load(); }
};

}  // namespace cdpr::test
