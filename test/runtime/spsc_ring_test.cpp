#include "cdpr/runtime/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

#include "runtime/stress_support.hpp"

namespace cdpr::runtime {
namespace {

TEST(SpscRing, TryPushRefusesWhenFull) {
  SpscRing<std::uint32_t> r(3);
  EXPECT_TRUE(r.try_push(1));
  EXPECT_TRUE(r.try_push(2));
  EXPECT_TRUE(r.try_push(3));
  EXPECT_FALSE(r.try_push(4));
  EXPECT_EQ(r.size(), 3u);
  EXPECT_EQ(r.drops(), 0u);
  EXPECT_EQ(r.try_pop(), 1u);
  EXPECT_EQ(r.try_pop(), 2u);
  EXPECT_EQ(r.try_pop(), 3u);
  EXPECT_EQ(r.try_pop(), std::nullopt);
}

TEST(SpscRing, DropOldestReturnsAndCountsTheDroppedItem) {
  SpscRing<std::uint32_t> r(2);
  EXPECT_EQ(r.push_drop_oldest(10), std::nullopt);
  EXPECT_EQ(r.push_drop_oldest(11), std::nullopt);
  EXPECT_EQ(r.push_drop_oldest(12), 10u);
  EXPECT_EQ(r.push_drop_oldest(13), 11u);
  EXPECT_EQ(r.drops(), 2u);
  EXPECT_EQ(r.try_pop(), 12u);
  EXPECT_EQ(r.push_drop_oldest(14), std::nullopt);
  EXPECT_EQ(r.try_pop(), 13u);
  EXPECT_EQ(r.try_pop(), 14u);
  EXPECT_EQ(r.try_pop(), std::nullopt);
  EXPECT_EQ(r.pushed(), 5u);
}

TEST(SpscRing, CapacityOne) {
  SpscRing<std::uint64_t> r(1);
  EXPECT_EQ(r.push_drop_oldest(1), std::nullopt);
  EXPECT_EQ(r.push_drop_oldest(2), 1u);
  EXPECT_EQ(r.try_pop(), 2u);
  EXPECT_EQ(r.try_pop(), std::nullopt);
}

// A fast producer that drops the oldest against a consumer that stalls: every item is either
// received (in increasing order) or handed back to the producer as dropped, never both, never
// neither, and drops() counts exactly the dropped ones.
void stress_drop_oldest(std::uint64_t n, int consumer_stall_one_in, int producer_stall_one_in) {
  SpscRing<std::uint32_t> ring(8);
  std::vector<std::uint8_t> dropped(n, 0), received(n, 0);
  std::uint64_t dropped_count = 0;
  std::thread producer([&] {
    test::Pacer pace(3, producer_stall_one_in, 2000);
    for (std::uint64_t i = 0; i < n; ++i) {
      if (auto d = ring.push_drop_oldest(static_cast<std::uint32_t>(i))) {
        ++dropped[*d];
        ++dropped_count;
      }
      pace.step();
    }
  });
  std::uint64_t received_count = 0;
  std::int64_t last = -1;
  std::uint64_t out_of_order = 0;
  test::Pacer pace(4, consumer_stall_one_in, 3000);
  for (;;) {
    auto v = ring.try_pop();
    if (!v) {
      if (ring.pushed() == n && ring.size() == 0) break;
      std::this_thread::yield();
      continue;
    }
    if (static_cast<std::int64_t>(*v) <= last) ++out_of_order;
    last = *v;
    ++received[*v];
    ++received_count;
    pace.step();
  }
  producer.join();
  while (auto v = ring.try_pop()) {  // anything published after the loop's last look
    ++received[*v];
    ++received_count;
  }
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(received_count + dropped_count, n);
  EXPECT_EQ(ring.drops(), dropped_count);
  std::uint64_t bad = 0;
  for (std::uint64_t i = 0; i < n; ++i) bad += (received[i] + dropped[i] != 1) ? 1 : 0;
  EXPECT_EQ(bad, 0u) << "items lost or duplicated";
  EXPECT_GT(dropped_count, 0u);   // the consumer really was slower at times
  EXPECT_GT(received_count, 0u);
}

TEST(SpscRing, StressSlowConsumerDropsAreAccountedFor) { stress_drop_oldest(test::stress_items(3'000'000), 50, 0); }

TEST(SpscRing, StressBothSidesStall) { stress_drop_oldest(test::stress_items(3'000'000), 300, 500); }

}  // namespace
}  // namespace cdpr::runtime
