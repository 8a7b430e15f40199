#include "cdpr/io/mjpeg_decoder.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <cmath>
#include <random>

#include "io/frame_test_support.hpp"

namespace cdpr::io {
namespace {

double mean_abs_y_error(const test::Bgr& img, const YCbCrView& v) {
  double sum = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = &img.px[static_cast<std::size_t>((y * img.width + x) * 3)];
      sum += std::abs(v.y.row(y)[x] - (0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]));
    }
  return sum / (img.width * img.height);
}

TEST(MjpegDecoder, DecodesEverySubsamplingIntoThePool) {
  const test::Bgr img = test::synthetic_scene(160, 120, 1);
  FrameBuffer out(160, 120);
  MjpegDecoder dec;
  struct Case {
    int subsamp, cw, ch;
  };
  for (Case c : {Case{TJSAMP_420, 80, 60}, Case{TJSAMP_422, 80, 120}, Case{TJSAMP_444, 160, 120}}) {
    auto r = dec.decode(test::encode_jpeg(img, c.subsamp), out);
    ASSERT_TRUE(r) << r.error().message;
    const YCbCrView v = out.view();
    EXPECT_EQ(v.y.width, 160);
    EXPECT_EQ(v.y.height, 120);
    EXPECT_EQ(v.cb.width, c.cw);
    EXPECT_EQ(v.cb.height, c.ch);
    EXPECT_LT(mean_abs_y_error(img, v), 1.5);
    // The red square is red in Cr (well above neutral) at its centre.
    const int sx = (160 / 3 + 5) % (160 - 160 / 6) + 160 / 12, sy = 120 / 3 + 160 / 12;
    EXPECT_GT(v.cr.row(sy * c.ch / 120)[sx * c.cw / 160], 180);
  }
  auto r = dec.decode(test::encode_jpeg(img, TJSAMP_GRAY), out);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(out.view().cb.width, 80);
  EXPECT_EQ(out.view().cr.row(10)[10], 128);
}

TEST(MjpegDecoder, TruncatedJpegIsAnErrorAtEveryLength) {
  const auto jpeg = test::encode_jpeg(test::synthetic_scene(96, 64, 2), TJSAMP_420);
  FrameBuffer out(96, 64);
  MjpegDecoder dec;
  for (std::size_t n = 0; n < jpeg.size(); n += (n < 700 ? 1 : 37)) {
    auto r = dec.decode(std::span(jpeg.data(), n), out);
    EXPECT_FALSE(r) << "accepted a JPEG cut to " << n << " of " << jpeg.size() << " bytes";
  }
  { auto ok = dec.decode(jpeg, out); EXPECT_TRUE(ok) << ok.error().message; }  // the decoder is still fine afterwards
}

TEST(MjpegDecoder, GarbageAndCorruptionAreErrorsNotCrashes) {
  const auto jpeg = test::encode_jpeg(test::synthetic_scene(96, 64, 3), TJSAMP_422);
  FrameBuffer out(96, 64);
  MjpegDecoder dec;
  std::mt19937 rng(5);
  std::vector<std::uint8_t> garbage(5000);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng());
  EXPECT_FALSE(dec.decode(garbage, out));
  garbage[0] = 0xff;
  garbage[1] = 0xd8;  // a JPEG start marker followed by noise
  EXPECT_FALSE(dec.decode(garbage, out));
  EXPECT_FALSE(dec.decode({}, out));
  int accepted = 0;
  for (int i = 0; i < 300; ++i) {  // flipped bytes: may decode (entropy data) but must not crash
    auto m = jpeg;
    for (int k = 0; k < 4; ++k) m[rng() % m.size()] = static_cast<std::uint8_t>(rng());
    accepted += dec.decode(m, out) ? 1 : 0;
  }
  EXPECT_LT(accepted, 300);
  EXPECT_TRUE(dec.decode(jpeg, out));
}

TEST(MjpegDecoder, FrameLargerThanThePoolIsAnError) {
  const auto jpeg = test::encode_jpeg(test::synthetic_scene(128, 96, 1), TJSAMP_420);
  FrameBuffer small(64, 48);
  MjpegDecoder dec;
  auto r = dec.decode(jpeg, small);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("does not fit"), std::string::npos);
}

}  // namespace
}  // namespace cdpr::io

namespace cdpr::io {
namespace {

// decode_windows fills the MCUs under the windows with exactly decode()'s samples (both use
// libjpeg-turbo's integer IDCT; chroma replicated, not interpolated) and leaves the rest alone.
TEST(MjpegDecoderWindows, SamplesUnderTheWindowsEqualTheWholeDecode) {
  const test::Bgr img = test::synthetic_scene(613, 459, 3);
  for (int subsamp : {TJSAMP_420, TJSAMP_422, TJSAMP_440, TJSAMP_444}) {
    const std::vector<std::uint8_t> jpeg = test::encode_jpeg(img, subsamp);
    MjpegDecoder dec;
    FrameBuffer full(613, 459), part(613, 459);
    ASSERT_TRUE(dec.decode(jpeg, full));
    for (int k = 0; k < 2; ++k) {  // twice: the decoder is reused
      std::memset(part.y_data(), 7, static_cast<std::size_t>(part.y_stride()) * static_cast<std::size_t>(part.rows()));
      std::memset(part.cb_data(), 7, static_cast<std::size_t>(part.chroma_stride()) * static_cast<std::size_t>(part.rows()));
      std::memset(part.cr_data(), 7, static_cast<std::size_t>(part.chroma_stride()) * static_cast<std::size_t>(part.rows()));
      const PixelRect windows[] = {{20, 10, 90, 70}, {500, 15, 613, 80}, {250, 300, 330, 459}};
      auto r = dec.decode_windows(jpeg, windows, part);
      ASSERT_TRUE(r) << r.error().message;
      const YCbCrView f = full.view(), p = part.view();
      ASSERT_EQ(p.y.width, 613);
      ASSERT_EQ(p.cb.width, f.cb.width);
      ASSERT_EQ(p.cb.height, f.cb.height);
      const int sx = f.cb.width == f.y.width ? 1 : 2, sy = f.cb.height == f.y.height ? 1 : 2;
      for (const PixelRect& w : windows) {
        for (int y = w.y0; y < w.y1; ++y) {
          for (int x = w.x0; x < w.x1; ++x) {
            ASSERT_EQ(p.y.row(y)[x], f.y.row(y)[x]) << subsamp << " at " << x << "," << y;
            ASSERT_EQ(p.cb.row(y / sy)[x / sx], f.cb.row(y / sy)[x / sx]) << subsamp << " at " << x << "," << y;
            ASSERT_EQ(p.cr.row(y / sy)[x / sx], f.cr.row(y / sy)[x / sx]) << subsamp << " at " << x << "," << y;
          }
        }
      }
      // Below the lowest window nothing was decoded: the rows keep what they held.
      EXPECT_EQ(p.y.row(200)[5], 7);
    }
  }
}

TEST(MjpegDecoderWindows, CorruptAndTruncatedDataAreErrors) {
  const test::Bgr img = test::synthetic_scene(320, 240, 2);
  const std::vector<std::uint8_t> jpeg = test::encode_jpeg(img, TJSAMP_420);
  MjpegDecoder dec;
  FrameBuffer out(320, 240);
  const PixelRect windows[] = {{0, 0, 320, 240}};
  for (std::size_t n : {std::size_t{2}, std::size_t{100}, jpeg.size() / 2}) {
    EXPECT_FALSE(dec.decode_windows(std::span(jpeg.data(), n), windows, out)) << n;
  }
  std::vector<std::uint8_t> bad = jpeg;
  for (std::size_t i = bad.size() / 3; i < bad.size() / 3 + 64; ++i) bad[i] = 0xFF;
  EXPECT_FALSE(dec.decode_windows(bad, windows, out));
  EXPECT_TRUE(dec.decode_windows(jpeg, windows, out));  // a good frame after bad ones
  FrameBuffer small(100, 100);
  EXPECT_FALSE(dec.decode_windows(jpeg, windows, small));
}

}  // namespace
}  // namespace cdpr::io
