// The user's view's copy of a frame (runtime/image_tap.hpp): decimated so that pixel (i, j) of
// the copy is the frame's (step i, step j), at most ImageTap::kMaxWidthPx wide, at most at the
// rate asked, with the frame's time and sequence.
#include <gtest/gtest.h>

#include <algorithm>

#include "cdpr/runtime/image_tap.hpp"

namespace cdpr::runtime {
namespace {

// A 4:2:0 frame whose samples encode their own position.
void fill(io::FrameBuffer& f, int w, int h) {
  ASSERT_TRUE(f.set_size(w, h, (w + 1) / 2, (h + 1) / 2));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) f.y_data()[y * f.y_stride() + x] = static_cast<std::uint8_t>((x + 3 * y) & 0xff);
  }
  for (int y = 0; y < (h + 1) / 2; ++y) {
    for (int x = 0; x < (w + 1) / 2; ++x) {
      f.cb_data()[y * f.chroma_stride() + x] = static_cast<std::uint8_t>(x & 0xff);
      f.cr_data()[y * f.chroma_stride() + x] = static_cast<std::uint8_t>(y & 0xff);
    }
  }
}

TEST(ImageTap, CopiesEveryStepthPixelWithTheFramesTimeAndSequence) {
  io::FrameBuffer f(1920, 1080);
  fill(f, 1920, 1080);
  f.capture_ns = 123'000'000;
  f.sequence = 42;
  ImageTap tap(5.0, 1920, 1080);
  ASSERT_TRUE(tap.offer(f, 1'000'000'000));
  const ImageCopy* c = tap.take();
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->step, 3);
  EXPECT_EQ(c->width_px, 640);
  EXPECT_EQ(c->height_px, 360);
  EXPECT_EQ(c->chroma_width_px, 320);
  EXPECT_EQ(c->chroma_height_px, 180);
  EXPECT_EQ(c->frame_width_px, 1920);
  EXPECT_EQ(c->capture_ns, 123'000'000);
  EXPECT_EQ(c->sequence, 42u);
  const YCbCrView v = c->view();
  for (int j : {0, 1, 100, 359}) {
    for (int i : {0, 7, 639}) {
      EXPECT_EQ(v.y.row(j)[i], static_cast<std::uint8_t>((3 * i + 9 * j) & 0xff)) << i << "," << j;
    }
  }
  EXPECT_EQ(v.cb.row(10)[100], static_cast<std::uint8_t>(300 & 0xff));
  EXPECT_EQ(v.cr.row(10)[100], 30);
  EXPECT_EQ(tap.take(), nullptr);  // nothing new since
}

// A frame handed over as JPEG may have only its tracking windows decoded: its bytes are copied.
TEST(ImageTap, AFrameHandedOverAsJpegIsCopiedAsItsBytes) {
  io::FrameBuffer f(1920, 1080);
  fill(f, 1920, 1080);
  f.jpeg.assign({0xff, 0xd8, 0x01, 0x02, 0xff, 0xd9});
  f.sequence = 7;
  ImageTap tap(5.0, 1920, 1080);
  ASSERT_TRUE(tap.offer(f, 1'000'000'000));
  const ImageCopy* c = tap.take();
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->is_jpeg);
  ASSERT_EQ(c->jpeg_size, f.jpeg.size());
  EXPECT_TRUE(std::equal(f.jpeg.begin(), f.jpeg.end(), c->jpeg.begin()));
  EXPECT_EQ(c->sequence, 7u);
  f.jpeg.clear();  // the next one holds its planes: copied as planes
  ASSERT_TRUE(tap.offer(f, 2'000'000'000));
  c = tap.take();
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(c->is_jpeg);
  EXPECT_EQ(c->width_px, 640);
}

TEST(ImageTap, CopiesAtMostAtItsRate) {
  io::FrameBuffer f(640, 480);
  fill(f, 640, 480);
  ImageTap tap(5.0, 640, 480);
  int copies = 0;
  // 15 frames a second for two seconds: 5 Hz is every third frame.
  for (std::int64_t k = 0; k < 30; ++k) copies += tap.offer(f, 1'000'000'000 + k * 66'666'667) ? 1 : 0;
  EXPECT_EQ(copies, 10);
  const ImageCopy* c = tap.take();
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->step, 1);
  EXPECT_EQ(c->width_px, 640);
  EXPECT_EQ(c->height_px, 480);
}

TEST(ImageTap, ANarrowTallFrameFitsAndAnOversizedOneIsNotCopied) {
  io::FrameBuffer tall(1920, 1080);
  fill(tall, 600, 1080);
  ImageTap tap(5.0, 1920, 1080);
  ASSERT_TRUE(tap.offer(tall, 1'000'000'000));
  EXPECT_EQ(tap.take()->height_px, 1080);
  io::FrameBuffer wide(2560, 1440);  // step 4: 640 x 360 fits
  fill(wide, 2560, 1440);
  ASSERT_TRUE(tap.offer(wide, 2'000'000'000));
  EXPECT_EQ(tap.take()->step, 4);
  io::FrameBuffer tall_big(640, 1440);  // step 1: 1440 rows, more than the tap was made for
  fill(tall_big, 600, 1440);
  EXPECT_FALSE(tap.offer(tall_big, 3'000'000'000));
}

}  // namespace
}  // namespace cdpr::runtime
