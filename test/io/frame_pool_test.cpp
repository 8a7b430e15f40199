#include "cdpr/io/frame_pool.hpp"

#include <gtest/gtest.h>

#include <set>

namespace cdpr::io {
namespace {

TEST(FramePool, AcquireReleaseAndExhaustion) {
  auto pool = FramePool::create(3, 64, 48);
  ASSERT_TRUE(pool) << pool.error().message;
  auto& p = **pool;
  EXPECT_EQ(p.size(), 3);
  std::set<std::uint32_t> got;
  for (int i = 0; i < 3; ++i) {
    auto h = p.acquire();
    ASSERT_TRUE(h);
    got.insert(*h);
  }
  EXPECT_EQ(got.size(), 3u);
  EXPECT_FALSE(p.acquire());
  EXPECT_EQ(p.available(), 0);
  p.release(1);
  EXPECT_EQ(p.acquire(), 1u);
}

TEST(FramePool, BuffersHoldTheirSizeAndViews) {
  auto pool = FramePool::create(1, 64, 48);
  ASSERT_TRUE(pool);
  FrameBuffer& b = (*pool)->buffer(0);
  EXPECT_FALSE(b.set_size(65, 48, 33, 24));
  EXPECT_FALSE(b.set_size(64, 48, 65, 24));
  ASSERT_TRUE(b.set_size(63, 47, 32, 24));
  const YCbCrView v = b.view();
  EXPECT_EQ(v.y.width, 63);
  EXPECT_EQ(v.y.stride, 64);
  EXPECT_EQ(v.cb.width, 32);
  EXPECT_EQ(v.cr.height, 24);
}

TEST(FramePool, CreateRejectsBadSizes) {
  EXPECT_FALSE(FramePool::create(0, 64, 48));
  EXPECT_FALSE(FramePool::create(65, 64, 48));
  EXPECT_FALSE(FramePool::create(2, 0, 48));
  EXPECT_TRUE(FramePool::create(64, 8, 8));
}

}  // namespace
}  // namespace cdpr::io
