// Non-owning views of 8-bit image planes, shared by the camera sources (io/), the vision
// pipeline and the simulator. A view never allocates; its owner keeps the pixels alive.
#pragma once

#include <cstddef>
#include <cstdint>

namespace cdpr {

/// One 8-bit plane: `data[y * stride + x]`, stride in bytes.
struct PlaneView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  const std::uint8_t* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
};

/// A rectangle of image pixels, [x0, x1) x [y0, y1), px: what a partial decode must fill (the
/// detector's tracking windows, handed from the vision stage to the JPEG decoder).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool operator==(const PixelRect&) const = default;
};

/// Full-range BT.601 YCbCr (JPEG) planes as a webcam's MJPEG decodes to. Chroma planes may be
/// subsampled (4:2:0: half width and height, 4:2:2: half width); their sizes say which.
struct YCbCrView {
  PlaneView y;
  PlaneView cb;
  PlaneView cr;
};

/// Chroma samples per luma pixel along one axis of a YCbCr frame: 1 (full resolution) or 1/2
/// (subsampled: ceil(n / 2) samples, the last one covering a single pixel when n is odd). Not
/// chroma_n / luma_n, which for an odd n (307 / 613) would misplace every chroma sample.
inline double chroma_per_luma(int chroma_n, int luma_n) { return chroma_n == luma_n ? 1.0 : 0.5; }

}  // namespace cdpr
