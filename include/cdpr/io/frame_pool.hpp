// Fixed pool of frame buffers, allocated once at start so capture never allocates per frame
// (DESIGN.md). A frame travels capture -> vision as a small integer handle (its pool index)
// through an SpscRing; the consumer releases it when done. Each buffer holds full-range BT.601
// YCbCr planes (JPEG's colour space) sized for the largest frame; chroma planes have room for
// 4:4:4, the view says the actual subsampling (4:2:0 from most webcams' MJPEG and from YUYV).
// Threads: acquire()/release() are lock-free and may be called from any thread; a buffer is
// written only by the thread that acquired it, until it is handed on.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::io {

class FrameBuffer {
 public:
  FrameBuffer(int max_width_px, int max_height_px);

  /// Sets the size of the frame about to be written; false if it exceeds the buffer.
  bool set_size(int width_px, int height_px, int chroma_width_px, int chroma_height_px);

  std::uint8_t* y_data() { return y_.data(); }
  std::uint8_t* cb_data() { return cb_.data(); }
  std::uint8_t* cr_data() { return cr_.data(); }
  /// Row strides in bytes (the capacity width rounded up to kPadPx, for every plane).
  int y_stride() const { return stride_; }
  int chroma_stride() const { return stride_; }
  /// Rows each plane has room for (the capacity height rounded up to kPadPx).
  int rows() const { return rows_; }
  int max_width_px() const { return max_width_px_; }
  int max_height_px() const { return max_height_px_; }
  /// A JPEG decoder writes whole sampling units past the image's right and bottom edges (up to
  /// 1 px for 4:2:0 at an odd size): the planes have this much room beyond the capacity.
  static constexpr int kPadPx = 16;

  /// The frame currently held.
  YCbCrView view() const;
  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }

  /// CLOCK_MONOTONIC capture time (the driver's buffer timestamp for V4L2), ns.
  std::int64_t capture_ns = 0;
  /// Source's frame counter (driver sequence for V4L2; gaps mean the driver dropped frames).
  std::uint64_t sequence = 0;
  /// CLOCK_MONOTONIC time the source had the frame ready (the simulator: rendered and encoded;
  /// 0 = the source does not say). capture_ns -> ready_ns is the source's own time.
  std::int64_t ready_ns = 0;
  /// The frame's JPEG bytes when the source hands it over undecoded (the vision stage decodes
  /// it, only the tracking windows when it can); empty when the planes hold the frame. A source
  /// reserves its capacity once, so filling it does not allocate per frame.
  std::vector<std::uint8_t> jpeg;

 private:
  int max_width_px_, max_height_px_;
  int stride_, rows_;
  int width_px_ = 0, height_px_ = 0, chroma_width_px_ = 0, chroma_height_px_ = 0;
  std::vector<std::uint8_t> y_, cb_, cr_;
};

class FramePool {
 public:
  static constexpr int kMaxBuffers = 64;
  /// `count` buffers in [1, 64] of up to max_width_px x max_height_px.
  static Result<std::unique_ptr<FramePool>> create(int count, int max_width_px, int max_height_px);

  /// A free buffer's handle, or nullopt when all are in use.
  std::optional<std::uint32_t> acquire();
  /// Returns a buffer to the pool (each acquire() is released exactly once).
  void release(std::uint32_t handle);
  FrameBuffer& buffer(std::uint32_t handle) { return *buffers_[handle]; }
  int size() const { return static_cast<int>(buffers_.size()); }
  /// Free buffers now (a snapshot).
  int available() const;

 private:
  explicit FramePool(std::vector<std::unique_ptr<FrameBuffer>> buffers);
  std::vector<std::unique_ptr<FrameBuffer>> buffers_;
  std::atomic<std::uint64_t> free_mask_;  // bit i set: buffer i is free
};

}  // namespace cdpr::io
