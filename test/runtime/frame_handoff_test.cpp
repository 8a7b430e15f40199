// Capture -> vision hand-off of pooled frames through the drop-oldest ring (DESIGN.md).
#include <gtest/gtest.h>

#include <thread>

#include "cdpr/io/frame_pool.hpp"
#include "cdpr/runtime/spsc_ring.hpp"

namespace cdpr::io {
namespace {

// The daemon's capture -> vision hand-off: capture acquires, writes a frame number into the
// buffer, pushes the handle (dropping the oldest when vision is behind, recycling its buffer);
// vision checks what it gets and releases. No buffer is ever lost or used twice at once.
TEST(FrameHandOff, ThroughDropRingLosesNoBuffer) {
  auto pool = FramePool::create(6, 16, 16);
  ASSERT_TRUE(pool);
  FramePool& p = **pool;
  runtime::SpscRing<std::uint32_t> ring(4);
  constexpr std::uint64_t kFrames = 200'000;
  std::uint64_t starved = 0, bad = 0, received = 0;
  std::thread capture([&] {
    for (std::uint64_t f = 0; f < kFrames; ++f) {
      auto h = p.acquire();
      while (!h) {
        ++starved;
        std::this_thread::yield();
        h = p.acquire();
      }
      FrameBuffer& b = p.buffer(*h);
      b.sequence = f;
      b.y_data()[0] = static_cast<std::uint8_t>(f);
      if (auto dropped = ring.push_drop_oldest(*h)) p.release(*dropped);
    }
  });
  std::uint64_t last = 0;
  bool first = true;
  for (;;) {
    auto h = ring.try_pop();
    if (!h) {
      if (ring.pushed() == kFrames && ring.size() == 0) break;
      std::this_thread::yield();
      continue;
    }
    const FrameBuffer& b = p.buffer(*h);
    if (b.view().y.data[0] != static_cast<std::uint8_t>(b.sequence) || (!first && b.sequence <= last)) ++bad;
    last = b.sequence;
    first = false;
    ++received;
    p.release(*h);
  }
  capture.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(received + ring.drops(), kFrames);
  EXPECT_EQ(p.available(), 6);
}

}  // namespace
}  // namespace cdpr::io
