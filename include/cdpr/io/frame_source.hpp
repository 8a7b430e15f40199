// Where frames come from (DESIGN.md `FrameSource`): a V4L2 webcam, recorded frame files, or
// the simulator's camera. A source fills a pooled FrameBuffer (YCbCr planes, capture timestamp
// CLOCK_MONOTONIC ns, sequence number) and never allocates per frame on its hot path.
// Threads: a source belongs to the capture thread.
#pragma once

#include <cstdint>
#include <string>

#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"

namespace cdpr::io {

enum class GrabStatus {
  frame,    ///< `into` holds a new frame
  timeout,  ///< nothing within timeout_s (not an error; the caller decides when silence is one)
  end,      ///< the source has no more frames (files without loop)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Waits up to timeout_s for the next frame and writes it into `into`. An error (corrupt
  /// frame, device gone) leaves `into` unspecified; the source may be usable afterwards.
  virtual Result<GrabStatus> grab(FrameBuffer& into, double timeout_s) = 0;
  /// One-line description for logs and the health message ("v4l2 /dev/video0 1920x1080 MJPEG").
  virtual std::string describe() const = 0;
  /// After grab() returned an error: true when only that frame was bad (corrupt data) and the
  /// source goes on; false (the default) when the source itself failed and must be reopened.
  virtual bool last_error_was_frame() const { return false; }
  /// Frames the source lost before they reached grab() (V4L2 sequence gaps: the driver had no
  /// free buffer, or the bus lost them), since it was opened. Not the frames a consumer drops.
  virtual std::uint64_t frames_lost() const { return 0; }
};

/// CLOCK_MONOTONIC now, ns.
std::int64_t monotonic_now_ns();

}  // namespace cdpr::io
