// The latest frame for the user's view (`cdpr view`, CDPR_IMAGE), taken off the frame path:
// the vision thread offers every frame it measured; at most at `rate_hz` the tap copies it,
// decimated to at most kMaxWidthPx wide, into the write slot of a triple buffer whose three
// slots were allocated at construction. The image thread takes the newest copy and encodes it
// (runtime/image_thread.cpp). offer() never waits, locks or allocates; a copy the image thread
// has not taken yet is simply replaced by a newer one.
// Threads: one writer (the vision thread: offer), one reader (the image thread: take).
#pragma once

#include <cstdint>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/runtime/triple_buffer.hpp"

namespace cdpr::runtime {

/// A decimated copy of a frame's YCbCr planes: pixel (i, j) is the frame's (step i, step j).
struct ImageCopy {
  std::vector<std::uint8_t> y, cb, cr;  ///< sized once for the largest frame; rows `stride` apart
  int stride = 0;                        ///< bytes per row of every plane
  int width_px = 0, height_px = 0;       ///< of the copy
  int chroma_width_px = 0, chroma_height_px = 0;
  int frame_width_px = 0, frame_height_px = 0;
  int step = 1;
  std::int64_t capture_ns = 0;
  std::uint64_t sequence = 0;
  /// A frame the source handed over as JPEG (the vision stage may have decoded only its
  /// tracking windows): its bytes, copied instead of the planes; the image thread decodes them.
  bool is_jpeg = false;
  /// Sized once (kMaxJpegBytes; a copied vector keeps its size, not its capacity), the frame's
  /// bytes in the first jpeg_size.
  std::vector<std::uint8_t> jpeg;
  std::size_t jpeg_size = 0;

  /// The copy as planes (valid while the copy is not overwritten; not for an `is_jpeg` copy).
  YCbCrView view() const;
  /// Room for a decimated copy of frames up to max_width_px x max_height_px.
  static ImageCopy sized(int max_width_px, int max_height_px);
  /// Copies `frame` decimated to at most ImageTap::kMaxWidthPx wide; false if it does not fit.
  /// No allocation.
  bool copy_planes(const YCbCrView& frame);
};

class ImageTap {
 public:
  /// Copies are at most this wide (a frame is decimated by the smallest step that fits).
  static constexpr int kMaxWidthPx = 640;
  /// A JPEG frame larger than this is not copied (a 1080p webcam frame is 0.1-0.5 MB).
  static constexpr std::size_t kMaxJpegBytes = 2u << 20;
  /// `rate_hz` > 0: copies per second at most; frames up to max_width_px x max_height_px.
  ImageTap(double rate_hz, int max_width_px, int max_height_px);

  /// Vision thread: copies `frame` if a copy is due at `now_ns` (and the frame fits); true if
  /// it did. No wait, no lock, no allocation.
  bool offer(const io::FrameBuffer& frame, std::int64_t now_ns);
  /// Image thread: the newest copy if one was made since the last call, else nullptr. Valid
  /// until the next take().
  const ImageCopy* take();

  /// The decimation step for a frame `width_px` wide.
  static int step_for(int width_px) { return (width_px + kMaxWidthPx - 1) / kMaxWidthPx; }

 private:
  TripleBuffer<ImageCopy> copies_;
  std::int64_t period_ns_;
  std::int64_t last_copy_ns_ = 0;  // writer only
  bool copied_once_ = false;       // writer only
};

}  // namespace cdpr::runtime
