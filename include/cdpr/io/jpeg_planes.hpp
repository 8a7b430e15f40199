// Decodes a JPEG (file bytes) into its native full-range YCbCr planes without colour conversion,
// as the daemon's MJPEG path delivers them, so files can be measured on the same fast path. The
// decoding is the daemon's own (MjpegDecoder); this adds owning planes and file reading.
// Any libjpeg warning (truncated or corrupt data) is an error. Allocates; tools and tests only.
//
// jpeg_plane_layout() is the one place that knows how large libjpeg-turbo's planes are: every
// buffer a JPEG is decoded into is sized or checked with it. The decoder
// writes whole sampling units, so a luma plane is padded to the chroma subsampling (4:2:0 at
// 613x459 writes 614x460 luma bytes); the visible size is what the detector reads.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::io {

/// Plane sizes of one JPEG decoded to YCbCr planes, px. `padded_*` is what the decoder writes
/// (each plane needs padded_height rows of at least padded_width bytes); the rest is the image.
struct JpegPlaneLayout {
  int width = 0, height = 0;                   ///< luma, visible
  int chroma_width = 0, chroma_height = 0;     ///< Cb and Cr, visible (gray: 0)
  int padded_width = 0, padded_height = 0;     ///< luma as written
  int padded_chroma_width = 0, padded_chroma_height = 0;
  bool gray = false;
};

/// The layout for a JPEG header's size and turbojpeg subsampling (TJSAMP_*). Errors: a size
/// that is zero or larger than 16384 px a side, or a subsampling the detector cannot read
/// (4:1:1; grayscale is allowed here, each caller decides what to do with it).
Result<JpegPlaneLayout> jpeg_plane_layout(int width, int height, int tj_subsamp);

/// Where a decoder writes: three planes and their row strides, bytes.
struct PlaneTargets {
  std::uint8_t* y = nullptr;
  std::uint8_t* cb = nullptr;
  std::uint8_t* cr = nullptr;
  int y_stride = 0, chroma_stride = 0;
};

struct JpegPlanes {
  std::vector<std::uint8_t> y, cb, cr;
  int width = 0, height = 0;              ///< luma size, px
  int chroma_width = 0, chroma_height = 0;
  int y_stride = 0, chroma_stride = 0;    ///< bytes per row (the padded widths)
  YCbCrView view() const;
};

/// Colour JPEGs only (YCbCr 4:2:0, 4:2:2, 4:4:0 or 4:4:4); anything else is an error that says
/// what the image is.
Result<JpegPlanes> decode_jpeg_planes(std::span<const std::uint8_t> bytes);
/// Reads and decodes a file; the error names the file.
Result<JpegPlanes> read_jpeg_planes(const std::string& path);

}  // namespace cdpr::io
