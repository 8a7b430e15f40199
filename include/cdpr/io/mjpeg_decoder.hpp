// JPEG / MJPEG frame -> pooled YCbCr planes with libturbojpeg (tjDecompressToYUVPlanes: no
// colour conversion, no allocation per frame). Corrupt or truncated data is an error result
// (libjpeg warnings are treated as errors), never a crash. Keeps the JPEG's own subsampling
// (4:2:0, 4:2:2, 4:4:4, ...); grayscale gets neutral 4:2:0 chroma.
// Threads: one decoder per thread (it owns a turbojpeg handle).
#pragma once

#include <cstdint>
#include <span>

#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"

namespace cdpr::io {

class MjpegDecoder {
 public:
  MjpegDecoder();
  ~MjpegDecoder();
  MjpegDecoder(const MjpegDecoder&) = delete;
  MjpegDecoder& operator=(const MjpegDecoder&) = delete;

  /// Decodes one JPEG image into `out` (size set from the JPEG header).
  Result<void> decode(std::span<const std::uint8_t> jpeg, FrameBuffer& out);

 private:
  Result<void> decode_once(std::span<const std::uint8_t> jpeg, FrameBuffer& out);
  void* handle_;  // tjhandle; turbojpeg.h stays out of this header
};

}  // namespace cdpr::io
