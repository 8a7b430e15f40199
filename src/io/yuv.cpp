#include "cdpr/io/yuv.hpp"

#include <array>
#include <string>

namespace cdpr::io {

namespace {

// 16.16 fixed point BT.601 full-range coefficients (JFIF), rounded to nearest.
constexpr int kYR = 19595, kYG = 38470, kYB = 7471;        // 0.299, 0.587, 0.114
constexpr int kCbR = -11059, kCbG = -21709, kCbB = 32768;  // -0.168736, -0.331264, 0.5
constexpr int kCrR = 32768, kCrG = -27439, kCrB = -5329;   // 0.5, -0.418688, -0.081312

inline std::uint8_t clamp8(int v) { return static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v)); }

Result<void> prepare(FrameBuffer& out, int w, int h) {
  if (!out.set_size(w, h, (w + 1) / 2, (h + 1) / 2)) {
    return fail("frame " + std::to_string(w) + "x" + std::to_string(h) + " does not fit the " +
                std::to_string(out.max_width_px()) + "x" + std::to_string(out.max_height_px()) + " frame buffers");
  }
  return {};
}

struct RangeLut {
  std::array<std::uint8_t, 256> y{}, c{};
  RangeLut() {
    for (int i = 0; i < 256; ++i) {
      y[static_cast<std::size_t>(i)] = clamp8(((i - 16) * 255 * 2 + 219) / (2 * 219));
      const int d = (i - 128) * 255;
      c[static_cast<std::size_t>(i)] = clamp8(128 + (d >= 0 ? (2 * d + 224) / 448 : -((-2 * d + 224) / 448)));
    }
  }
};

}  // namespace

Result<void> bgr_to_ycbcr420(const std::uint8_t* bgr, int w, int h, std::ptrdiff_t stride, FrameBuffer& out) {
  if (bgr == nullptr || w <= 0 || h <= 0 || stride < static_cast<std::ptrdiff_t>(w) * 3) {
    return fail("bad BGR image");
  }
  if (auto r = prepare(out, w, h); !r) return r;
  const std::ptrdiff_t ys = out.y_stride(), cs = out.chroma_stride();
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* p = bgr + y * stride;
    std::uint8_t* yo = out.y_data() + y * ys;
    for (int x = 0; x < w; ++x, p += 3) {
      yo[x] = static_cast<std::uint8_t>((kYR * p[2] + kYG * p[1] + kYB * p[0] + 32768) >> 16);
    }
  }
  // Chroma from the 2x2 average of B, G, R (the conversion is linear, so this equals the
  // average of per-pixel chroma up to rounding); edge blocks use the pixels they have.
  for (int cy = 0; cy < (h + 1) / 2; ++cy) {
    const int y0 = 2 * cy, y1 = y0 + 1 < h ? y0 + 1 : y0;
    const std::uint8_t* r0 = bgr + y0 * stride;
    const std::uint8_t* r1 = bgr + y1 * stride;
    std::uint8_t* cbo = out.cb_data() + cy * cs;
    std::uint8_t* cro = out.cr_data() + cy * cs;
    for (int cx = 0; cx < (w + 1) / 2; ++cx) {
      const int x0 = 2 * cx * 3, x1 = (2 * cx + 1 < w ? 2 * cx + 1 : 2 * cx) * 3;
      const int b = r0[x0] + r0[x1] + r1[x0] + r1[x1];
      const int g = r0[x0 + 1] + r0[x1 + 1] + r1[x0 + 1] + r1[x1 + 1];
      const int r = r0[x0 + 2] + r0[x1 + 2] + r1[x0 + 2] + r1[x1 + 2];
      // Sums of 4: scale by 1/4 inside the shift; 128 offset in 16.16 is 128 << 16.
      cbo[cx] = clamp8((kCbR * r + kCbG * g + kCbB * b + (128 << 18) + (1 << 17)) >> 18);
      cro[cx] = clamp8((kCrR * r + kCrG * g + kCrB * b + (128 << 18) + (1 << 17)) >> 18);
    }
  }
  return {};
}

Result<void> yuyv_to_ycbcr420(const std::uint8_t* yuyv, int w, int h, std::ptrdiff_t stride, bool limited_range,
                              FrameBuffer& out) {
  if (yuyv == nullptr || w <= 0 || h <= 0 || (w % 2) != 0 || stride < static_cast<std::ptrdiff_t>(w) * 2) {
    return fail("bad YUYV image (width must be even)");
  }
  if (auto r = prepare(out, w, h); !r) return r;
  static const RangeLut lut;
  const std::ptrdiff_t ys = out.y_stride(), cs = out.chroma_stride();
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* p = yuyv + y * stride;
    std::uint8_t* yo = out.y_data() + y * ys;
    if (limited_range) {
      for (int x = 0; x < w; ++x) yo[x] = lut.y[p[2 * x]];
    } else {
      for (int x = 0; x < w; ++x) yo[x] = p[2 * x];
    }
  }
  for (int cy = 0; cy < (h + 1) / 2; ++cy) {
    const std::uint8_t* r0 = yuyv + (2 * cy) * stride;
    const std::uint8_t* r1 = yuyv + (2 * cy + 1 < h ? 2 * cy + 1 : 2 * cy) * stride;
    std::uint8_t* cbo = out.cb_data() + cy * cs;
    std::uint8_t* cro = out.cr_data() + cy * cs;
    for (int cx = 0; cx < w / 2; ++cx) {
      const int u = (r0[4 * cx + 1] + r1[4 * cx + 1] + 1) >> 1;
      const int v = (r0[4 * cx + 3] + r1[4 * cx + 3] + 1) >> 1;
      cbo[cx] = limited_range ? lut.c[static_cast<std::size_t>(u)] : static_cast<std::uint8_t>(u);
      cro[cx] = limited_range ? lut.c[static_cast<std::size_t>(v)] : static_cast<std::uint8_t>(v);
    }
  }
  return {};
}

}  // namespace cdpr::io
