#include "cdpr/io/yuv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "cdpr/io/mjpeg_decoder.hpp"
#include "io/frame_test_support.hpp"

namespace cdpr::io {
namespace {

double y_of(const std::uint8_t* p) { return 0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]; }
double cb_of(const std::uint8_t* p) { return 128 - 0.168736 * p[2] - 0.331264 * p[1] + 0.5 * p[0]; }
double cr_of(const std::uint8_t* p) { return 128 + 0.5 * p[2] - 0.418688 * p[1] - 0.081312 * p[0]; }

TEST(Yuv, BgrMatchesTheBt601FullRangeFormula) {
  std::mt19937 rng(11);
  for (auto [w, h] : {std::pair{64, 48}, std::pair{33, 17}}) {  // even and odd sizes
    test::Bgr img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w * h * 3))};
    for (auto& v : img.px) v = static_cast<std::uint8_t>(rng() & 0xff);
    FrameBuffer out(64, 48);
    ASSERT_TRUE(bgr_to_ycbcr420(img.px.data(), w, h, w * 3, out));
    const YCbCrView v = out.view();
    ASSERT_EQ(v.cb.width, (w + 1) / 2);
    ASSERT_EQ(v.cb.height, (h + 1) / 2);
    double worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) worst = std::max(worst, std::abs(v.y.row(y)[x] - y_of(img.at(x, y))));
    EXPECT_LE(worst, 0.5 + 1e-9);  // correctly rounded
    worst = 0;
    for (int cy = 0; cy < v.cb.height; ++cy) {
      for (int cx = 0; cx < v.cb.width; ++cx) {
        double cb = 0, cr = 0;
        int n = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int x = std::min(2 * cx + dx, w - 1), y = std::min(2 * cy + dy, h - 1);
            cb += cb_of(img.at(x, y));
            cr += cr_of(img.at(x, y));
            ++n;
          }
        worst = std::max({worst, std::abs(v.cb.row(cy)[cx] - cb / n), std::abs(v.cr.row(cy)[cx] - cr / n)});
      }
    }
    EXPECT_LE(worst, 0.51);
  }
}

// The two ways a frame file arrives (PNG through the conversion, JPEG through turbojpeg) give
// the same planes up to JPEG's own loss.
TEST(Yuv, BgrConversionAgreesWithTheJpegPath) {
  const test::Bgr img = test::synthetic_scene(320, 240, 3);
  FrameBuffer converted(320, 240), decoded(320, 240);
  ASSERT_TRUE(bgr_to_ycbcr420(img.px.data(), img.width, img.height, img.width * 3, converted));
  MjpegDecoder dec;
  ASSERT_TRUE(dec.decode(test::encode_jpeg(img, TJSAMP_420, 100), decoded));
  const YCbCrView a = converted.view(), b = decoded.view();
  ASSERT_EQ(b.cb.width, a.cb.width);
  ASSERT_EQ(b.cb.height, a.cb.height);
  auto compare = [](const PlaneView& p, const PlaneView& q, double mean_max, int abs_max) {
    double sum = 0;
    int worst = 0;
    for (int y = 0; y < p.height; ++y)
      for (int x = 0; x < p.width; ++x) {
        const int d = std::abs(int{p.row(y)[x]} - int{q.row(y)[x]});
        sum += d;
        worst = std::max(worst, d);
      }
    EXPECT_LE(sum / (p.width * p.height), mean_max);
    EXPECT_LE(worst, abs_max);
  };
  compare(a.y, b.y, 0.6, 4);
  // libjpeg's chroma downsampling is also a 2x2 box; edges of the red square differ most.
  compare(a.cb, b.cb, 1.0, 12);
  compare(a.cr, b.cr, 1.0, 12);
}

TEST(Yuv, YuyvFullAndLimitedRange) {
  // 4x2 YUYV: Y0 U Y1 V per pixel pair.
  const std::uint8_t row0[8] = {16, 16, 235, 240, 128, 128, 50, 100};
  const std::uint8_t row1[8] = {16, 20, 235, 240, 128, 130, 60, 104};
  std::uint8_t frame[16];
  std::copy(row0, row0 + 8, frame);
  std::copy(row1, row1 + 8, frame + 8);
  FrameBuffer out(4, 2);
  ASSERT_TRUE(yuyv_to_ycbcr420(frame, 4, 2, 8, false, out));
  YCbCrView v = out.view();
  EXPECT_EQ(v.y.row(0)[0], 16);
  EXPECT_EQ(v.y.row(1)[3], 60);
  EXPECT_EQ(v.cb.width, 2);
  EXPECT_EQ(v.cb.height, 1);
  EXPECT_EQ(v.cb.row(0)[0], 18);   // (16 + 20) / 2
  EXPECT_EQ(v.cr.row(0)[1], 102);  // (100 + 104) / 2
  ASSERT_TRUE(yuyv_to_ycbcr420(frame, 4, 2, 8, true, out));
  v = out.view();
  EXPECT_EQ(v.y.row(0)[0], 0);    // black
  EXPECT_EQ(v.y.row(0)[1], 255);  // white
  EXPECT_EQ(v.y.row(0)[2], 130);  // (128-16)*255/219 = 130.4
  EXPECT_EQ(v.cb.row(0)[1], 129);  // 129 -> 128 + 255/224 = 129.1
  EXPECT_EQ(v.cr.row(0)[0], 255);  // 240 is full positive chroma
}

TEST(Yuv, BadInputsAreErrors) {
  FrameBuffer out(8, 8);
  std::uint8_t px[16 * 16 * 3] = {};
  EXPECT_FALSE(bgr_to_ycbcr420(px, 16, 16, 48, out));  // larger than the buffer
  EXPECT_FALSE(bgr_to_ycbcr420(px, 8, 8, 8, out));     // stride too small
  EXPECT_FALSE(yuyv_to_ycbcr420(px, 7, 2, 14, false, out));  // odd width
  EXPECT_FALSE(yuyv_to_ycbcr420(nullptr, 8, 2, 16, false, out));
}

}  // namespace
}  // namespace cdpr::io
