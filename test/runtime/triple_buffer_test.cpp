#include "cdpr/runtime/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <thread>

#include "runtime/stress_support.hpp"

namespace cdpr::runtime {
namespace {

TEST(TripleBuffer, ReaderGetsNewestValue) {
  TripleBuffer<int> tb(-1);
  auto s = tb.read();
  EXPECT_EQ(*s.value, -1);
  EXPECT_EQ(s.generation, 0u);
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.publish(1), 1u);
  EXPECT_EQ(tb.publish(2), 2u);
  EXPECT_EQ(tb.publish(3), 3u);
  s = tb.read();
  EXPECT_EQ(*s.value, 3);
  EXPECT_EQ(s.generation, 3u);
  EXPECT_FALSE(tb.update());  // nothing new
  s = tb.read();
  EXPECT_EQ(*s.value, 3);
  tb.write_slot() = 4;
  tb.publish();
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(*tb.read().value, 4);
}

// A multi-word value that is only consistent when written completely.
struct Measurement {
  std::array<std::uint64_t, 12> words{};
};

TEST(TripleBuffer, StressReaderNeverSeesTornOrOlderValues) {
  const std::uint64_t n = test::stress_items(2'000'000);
  TripleBuffer<Measurement> tb;
  std::thread writer([&] {
    test::Pacer pace(5, 200, 2000);
    for (std::uint64_t g = 1; g <= n; ++g) {
      Measurement& m = tb.write_slot();
      for (auto& w : m.words) w = g;
      EXPECT_EQ(tb.publish(), g);
      pace.step();
    }
  });
  std::uint64_t last = 0, torn = 0, backwards = 0;
  test::Pacer pace(6, 100, 3000);
  while (last < n) {
    auto s = tb.read();
    for (auto w : s.value->words) torn += (w != s.generation) ? 1 : 0;
    if (s.generation < last) ++backwards;
    last = s.generation;
    pace.step();
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, n);           // the final value is always delivered
}

}  // namespace
}  // namespace cdpr::runtime
