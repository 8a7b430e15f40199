// One image file to measure (`cdpr detect`), read the way the daemon reads frames where it can:
// a JPEG (by its bytes, whatever its name) through the daemon's decoder, io::MjpegDecoder, to
// native YCbCr planes; anything else through OpenCV to 8-bit BGR (16-bit scaled to 8, alpha
// dropped; a PNG's chunks are checked first, so libpng never prints on a damaged one).
// Everything the detector cannot measure is a one-line reason naming the file: grayscale,
// CMYK, 4:1:1, truncated or corrupt data, not an image, too large. Buffers are kept and reused
// across files (replaced when an image does not fit), so one reader serves a batch.
// Threads: one reader per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/vision/detection.hpp"  // BgrView

namespace cdpr::io {

class ImageFile {
 public:
  /// Reads and decodes `path`; `want_bgr` also gives a JPEG's BGR pixels (for overlays). The
  /// error names the file.
  Result<void> load(const std::string& path, bool want_bgr);
  /// The same for a file's bytes (kept until the next call).
  Result<void> decode(std::span<const std::uint8_t> bytes, bool want_bgr);

  /// YCbCr planes (JPEG) or not (BGR only).
  bool has_planes() const { return has_planes_; }
  YCbCrView planes() const { return frame_->view(); }
  vision::BgrView bgr_view() const { return {bgr_.data, bgr_.cols, bgr_.rows, static_cast<std::ptrdiff_t>(bgr_.step), 3}; }
  /// BGR pixels: always for non-JPEG files, for JPEGs only when asked for.
  const cv::Mat& bgr() const { return bgr_; }

 private:
  Result<void> decode_jpeg(std::span<const std::uint8_t> bytes, bool want_bgr);
  Result<void> decode_other(std::span<const std::uint8_t> bytes);

  std::vector<std::uint8_t> bytes_;
  MjpegDecoder decoder_;
  std::unique_ptr<FrameBuffer> frame_;
  cv::Mat bgr_;
  bool has_planes_ = false;
};

}  // namespace cdpr::io
