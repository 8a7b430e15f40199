// JPEG / MJPEG frame -> pooled YCbCr planes with libturbojpeg (tjDecompressToYUVPlanes: no
// colour conversion, no allocation per frame). Corrupt or truncated data is an error result
// (libjpeg warnings are treated as errors), never a crash. Keeps the JPEG's own subsampling
// (4:2:0, 4:2:2, 4:4:0, 4:4:4); grayscale gets neutral 4:2:0 chroma; 4:1:1, CMYK and YCCK are
// errors that say so. Frames of any size up to the buffer's capacity, odd sizes included (the
// buffers have room for the decoder's padding, see jpeg_plane_layout in jpeg_planes.hpp).
// The daemon (camera, frame files), `cdpr detect` and decode_jpeg_planes (jpeg_planes.hpp) all
// decode with this one class.
// Threads: one decoder per thread (it owns a turbojpeg handle).
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/jpeg_planes.hpp"

namespace cdpr::io {

namespace detail {
struct JpegWindowState;  // libjpeg's decompressor for decode_windows (src/io/mjpeg_windows.hpp)
}

class MjpegDecoder {
 public:
  MjpegDecoder();
  ~MjpegDecoder();
  MjpegDecoder(const MjpegDecoder&) = delete;
  MjpegDecoder& operator=(const MjpegDecoder&) = delete;

  /// The plane sizes decode() would produce, from the JPEG header alone (no pixels decoded);
  /// an error for what decode() refuses regardless of the buffer (not a JPEG, colour space,
  /// subsampling, too large).
  Result<JpegPlaneLayout> read_header(std::span<const std::uint8_t> jpeg);
  /// Decodes one JPEG image into `out` (size set from the JPEG header).
  Result<void> decode(std::span<const std::uint8_t> jpeg, FrameBuffer& out);
  /// Decodes only the MCU rows and columns that cover `windows` (image px) into `out`, its size
  /// set from the header; the rest of the planes keeps what it held. libjpeg's scanline API:
  /// jpeg_crop_scanline to the windows' columns, jpeg_skip_scanlines over the rows between them
  /// (entropy decoding only), stopped after the lowest; YCbCr output with chroma replicated, not
  /// interpolated, so every sample equals decode()'s. Windows that share rows are decoded in one
  /// pass when that is cheaper than one pass each. Colour 4:2:0, 4:2:2, 4:4:0 and 4:4:4 only (else
  /// an error: decode() the whole frame); no windows decodes nothing.
  Result<void> decode_windows(std::span<const std::uint8_t> jpeg, std::span<const PixelRect> windows, FrameBuffer& out);
  /// Decodes into caller-owned planes laid out as `layout` (from read_header on the same bytes)
  /// says: each plane holds its padded rows at the given stride. Grayscale fills no chroma.
  Result<void> decode_into(std::span<const std::uint8_t> jpeg, const JpegPlaneLayout& layout, const PlaneTargets& out);

 private:
  Result<JpegPlaneLayout> header_once(std::span<const std::uint8_t> jpeg);
  Result<void> decode_once(std::span<const std::uint8_t> jpeg, FrameBuffer& out);
  void reset_handle();
  void* handle_;  // tjhandle; turbojpeg.h stays out of this header
  std::unique_ptr<detail::JpegWindowState> windows_;
};

}  // namespace cdpr::io
