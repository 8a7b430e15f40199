#include "cdpr/runtime/spsc_queue.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "runtime/stress_support.hpp"

namespace cdpr::runtime {
namespace {

TEST(SpscQueue, FifoAndFullAndEmpty) {
  SpscQueue<int> q(3);  // not a power of two on purpose
  EXPECT_EQ(q.capacity(), 3u);
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(q.front(), nullptr);
  EXPECT_TRUE(q.try_push(1));
  EXPECT_TRUE(q.try_push(2));
  EXPECT_TRUE(q.try_push(3));
  EXPECT_FALSE(q.try_push(4));
  EXPECT_EQ(q.size(), 3u);
  int v = 0;
  ASSERT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(q.try_push(4));
  for (int want : {2, 3, 4}) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(q.try_pop(v));
  EXPECT_TRUE(q.empty());
}

TEST(SpscQueue, ZeroCapacityIsRejected) { EXPECT_THROW(SpscQueue<int>(0), std::invalid_argument); }

struct Counted {
  static inline int alive = 0;
  std::string payload;
  explicit Counted(std::string p) : payload(std::move(p)) { ++alive; }
  Counted(Counted&& o) noexcept : payload(std::move(o.payload)) { ++alive; }
  Counted& operator=(Counted&& o) noexcept {
    payload = std::move(o.payload);
    return *this;
  }
  ~Counted() { --alive; }
};

TEST(SpscQueue, NonTrivialItemsAreDestroyedExactlyOnce) {
  Counted::alive = 0;
  {
    SpscQueue<Counted> q(4);
    ASSERT_TRUE(q.try_emplace("a long payload that does not fit small-string storage"));
    ASSERT_TRUE(q.try_emplace("b"));
    ASSERT_TRUE(q.try_emplace("c"));
    EXPECT_EQ(Counted::alive, 3);
    ASSERT_NE(q.front(), nullptr);
    EXPECT_EQ(q.front()->payload.substr(0, 6), "a long");
    q.pop();
    EXPECT_EQ(Counted::alive, 2);
  }  // the destructor destroys the two still queued
  EXPECT_EQ(Counted::alive, 0);
}

// Millions of items through a small queue with both sides stalling at random: every item
// arrives exactly once and in order.
TEST(SpscQueue, StressOrderPreservedNothingLost) {
  const std::uint64_t n = test::stress_items(4'000'000);
  SpscQueue<std::uint64_t> q(127);
  std::uint64_t producer_full = 0;
  std::thread producer([&] {
    test::Pacer pace(1, 1000, 2000);
    for (std::uint64_t i = 0; i < n; ++i) {
      while (!q.try_push(i)) {
        ++producer_full;
        std::this_thread::yield();  // the machine may have fewer free cores than threads
      }
      pace.step();
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t out_of_order = 0;
  test::Pacer pace(2, 700, 3000);
  while (expected < n) {
    std::uint64_t v = 0;
    if (!q.try_pop(v)) {
      std::this_thread::yield();
      continue;
    }
    if (v != expected) ++out_of_order;
    expected = v + 1;
    pace.step();
  }
  producer.join();
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(expected, n);
  EXPECT_TRUE(q.empty());
  // Both speeds must really have differed for the test to mean something.
  EXPECT_GT(producer_full, 0u);
}

}  // namespace
}  // namespace cdpr::runtime
