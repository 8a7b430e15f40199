// Where frames come from (DESIGN.md `FrameSource`): a V4L2 webcam, recorded frame files, or
// the simulator's camera. A source fills a pooled FrameBuffer (YCbCr planes, capture timestamp
// CLOCK_MONOTONIC ns, sequence number) and never allocates per frame on its hot path.
// Threads: a source belongs to the capture thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "cdpr/core/clock.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_pool.hpp"

namespace cdpr::io {

enum class GrabStatus {
  frame,    ///< `into` holds a new frame
  timeout,  ///< nothing within timeout_s (not an error; the caller decides when silence is one)
  end,      ///< the source has no more frames (files without loop)
};

/// A source's health: a small fixed value (no allocation), so the capture thread can publish it
/// with every grab; to_string() makes the one-line text, off the frame path.
struct SourceStatus {
  enum class State : std::uint8_t {
    ok,         ///< delivering (or simply quiet for now)
    opening,    ///< not opened yet
    reopening,  ///< lost; the next attempt in `seconds`, `detail` says why
    error,      ///< the last grab failed: `detail` (set by the capture thread)
    ended,      ///< no more frames (set by the capture thread)
    no_frames,  ///< nothing for `seconds` (set by the capture thread)
  };
  State state = State::ok;
  std::uint64_t reopens = 0;  ///< times a lost source was opened again
  std::uint64_t frames_lost = 0;  ///< the source's frames_lost() (filled in by the capture thread)
  /// The source notices silence itself (and reopens); else the capture thread reports it.
  bool watches_silence = false;
  double seconds = 0;
  std::array<char, 200> detail{};  ///< NUL-terminated, truncated

  void set_detail(std::string_view text);
  bool operator==(const SourceStatus&) const = default;
};

/// "ok", "opening", "reopening in 0.5 s: <why>", "error: <why>", "failed: the frame source
/// ended", "no frames for 5 s".
std::string to_string(const SourceStatus& s);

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
  /// The source's own health (ok unless the source can lose its device); no allocation.
  virtual SourceStatus status() const { return {}; }
};

/// The capture clock (core/clock.hpp), here too for the sources and their users.
using cdpr::monotonic_now_ns;

}  // namespace cdpr::io
