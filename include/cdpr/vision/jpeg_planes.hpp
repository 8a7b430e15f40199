// Decodes a JPEG (file bytes) into its native full-range YCbCr planes without colour conversion,
// as the daemon's MJPEG path delivers them, so files can be measured on the same fast path.
// Any libjpeg warning (truncated or corrupt data) is an error. Allocates; not for hot loops.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::vision {

struct JpegPlanes {
  std::vector<std::uint8_t> y, cb, cr;
  int width = 0, height = 0;              ///< luma size, px
  int chroma_width = 0, chroma_height = 0;
  YCbCrView view() const;
};

Result<JpegPlanes> decode_jpeg_planes(std::span<const std::uint8_t> bytes);
/// Reads and decodes a file; the error names the file.
Result<JpegPlanes> read_jpeg_planes(const std::string& path);

}  // namespace cdpr::vision
