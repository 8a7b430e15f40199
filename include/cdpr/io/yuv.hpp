// Colour conversions into the pooled YCbCr planes: full-range BT.601 (JPEG's definition, what
// MJPEG decodes to), 4:2:0 chroma (2x2 averages). Pure functions; any thread; no allocation.
#pragma once

#include <cstddef>
#include <cstdint>

#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"

namespace cdpr::io {

/// 8-bit BGR (OpenCV's order) pixels, `stride` bytes per row -> Y, Cb, Cr 4:2:0.
Result<void> bgr_to_ycbcr420(const std::uint8_t* bgr, int width_px, int height_px, std::ptrdiff_t stride,
                             FrameBuffer& out);

/// Packed YUYV 4:2:2 (V4L2_PIX_FMT_YUYV) -> Y, Cb, Cr 4:2:0 (chroma of row pairs averaged).
/// `limited_range`: the camera sends studio swing (Y 16-235, C 16-240, V4L2's default for YUV),
/// which is expanded to full range so both camera formats give the same planes.
Result<void> yuyv_to_ycbcr420(const std::uint8_t* yuyv, int width_px, int height_px, std::ptrdiff_t stride,
                              bool limited_range, FrameBuffer& out);

}  // namespace cdpr::io
