// V4L2 webcam as a FrameSource: memory-mapped streaming (QUERYCAP, S_FMT with the preferred
// pixel formats in order -- MJPEG first, YUYV as fallback --, S_PARM for the frame rate,
// REQBUFS/QUERYBUF/mmap, QBUF/DQBUF with a poll timeout). The driver's buffer timestamp is
// kept (CLOCK_MONOTONIC ns), MJPEG is decoded with MjpegDecoder, YUYV converted to planes.
// The driver may adjust the size, format and rate asked for: what it gave is read back and is
// what width_px()/height_px()/fps()/describe() report. Sequence gaps are counted as lost frames;
// a corrupt frame is an error for that frame only (last_error_was_frame()). Camera controls
// (focus, exposure, white balance) are set at open, auto modes first, and read back.
// A camera that errors or disappears is not fatal: ReopeningSource closes it and reopens it
// with the Backoff policy, reporting the error and its state.
// Threads: the capture thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cdpr/io/capture_options.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"

struct v4l2_buffer;  // linux/videodev2.h stays out of this header

namespace cdpr::io {

/// A camera control by its V4L2 name (as `v4l2-ctl -l` lists it) and the value to set.
struct V4l2Control {
  std::string name;
  std::int32_t value = 0;
};

/// What became of a control at open: `held` is the value read back from the camera; `note` is
/// empty when it holds what was asked, else why not ("not supported by this camera", ...).
struct V4l2ControlResult {
  std::string name;
  std::int32_t wanted = 0;
  std::int32_t held = 0;
  std::string note;
};

/// V4L2 control id of a name V4l2Control accepts (0 for an unknown name).
std::uint32_t v4l2_control_id(const std::string& name);
/// The name V4l2Control accepts for a V4L2 control id ("" when it is not one of them).
std::string v4l2_control_name(std::uint32_t id);

struct V4l2Options {
  std::string device = "/dev/video0";
  int width_px = 1920;
  int height_px = 1080;
  double fps = 30.0;
  std::vector<std::string> pixel_formats{"mjpeg", "yuyv"};  ///< preference order
  int buffer_count = 4;                                     ///< driver buffers to mmap
  /// Set at open (auto modes first, so the manual values they gate can take); a control the
  /// camera lacks or refuses is reported in controls(), not an error. An unknown name is.
  std::vector<V4l2Control> controls{};
};

/// The options capture: gives (device, size, rate, formats, controls), as the daemon opens it.
V4l2Options v4l2_options(const CaptureConfig& capture);

class V4l2Camera final : public FrameSource {
 public:
  static Result<std::unique_ptr<V4l2Camera>> open(const V4l2Options& options);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  Result<GrabStatus> grab(FrameBuffer& into, double timeout_s) override;
  std::string describe() const override;
  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  /// "MJPG" or "YUYV".
  const std::string& pixel_format() const { return format_name_; }
  /// Frame rate the driver set (0 if it reports none).
  double fps() const { return fps_; }
  /// YUYV row pitch the driver gave, bytes (0 for MJPEG).
  std::uint32_t bytes_per_line() const;
  bool last_error_was_frame() const override { return last_error_was_frame_; }
  std::uint64_t frames_lost() const override { return frames_lost_; }
  /// The controls asked for and what the camera holds.
  const std::vector<V4l2ControlResult>& controls() const { return controls_; }
  /// One line: the controls that do not hold what was asked ("" when all do).
  std::string control_problems() const;
  /// Tools only (`cdpr camera grab`): every MJPEG frame grabbed from now on is also copied,
  /// as the camera sent it, into `*out` (nullptr stops it). This allocates; the daemon never
  /// sets it.
  void copy_compressed_to(std::vector<std::uint8_t>* out) { compressed_copy_ = out; }

 private:
  struct Mapping {
    void* start;
    std::size_t length;
  };
  V4l2Camera() = default;
  Result<void> start(const V4l2Options& options);
  Result<void> negotiate_format(const V4l2Options& options);
  void negotiate_rate(double fps);
  Result<void> map_buffers(int count);
  Result<void> apply_controls(const std::vector<V4l2Control>& controls);
  Result<void> convert(const ::v4l2_buffer& b, FrameBuffer& into);
  void count_sequence(std::uint32_t sequence);

  int fd_ = -1;
  std::string device_;
  V4l2Options asked_;
  std::uint32_t fourcc_ = 0;
  std::string format_name_;
  int width_px_ = 0, height_px_ = 0;
  std::uint32_t bytes_per_line_ = 0;
  bool limited_range_ = true;
  double fps_ = 0;
  bool streaming_ = false;
  std::vector<Mapping> maps_;
  MjpegDecoder decoder_;
  bool last_error_was_frame_ = false;
  std::uint64_t frames_lost_ = 0;
  std::uint32_t expected_sequence_ = 0;  // uvcvideo numbers a stream's frames from 0
  std::vector<V4l2ControlResult> controls_;
  std::vector<std::uint8_t>* compressed_copy_ = nullptr;
};

/// Reopen delays: initial_s, then growing by `factor` per consecutive failure, capped at max_s.
/// Pure (no clock, no sleeping); tested directly.
class Backoff {
 public:
  Backoff(double initial_s, double factor, double max_s);
  /// Records a failure; returns how long to wait before the next attempt.
  double on_failure();
  /// Records a success: the next failure waits initial_s again.
  void reset() { failures_ = 0; }
  int consecutive_failures() const { return failures_; }

 private:
  double initial_s_, factor_, max_s_;
  int failures_ = 0;
};

/// Wraps a source that can fail (a camera): opens it through `open`, and when opening or a grab
/// fails, or no frame came for frame_timeout_s, drops it and reopens after the Backoff delay.
/// grab() then returns the error once (so it is counted and reported) and timeouts while
/// waiting. The clock and sleep are injectable so the policy is tested without waiting.
class ReopeningSource final : public FrameSource {
 public:
  using Opener = std::function<Result<std::unique_ptr<FrameSource>>()>;
  struct Clock {
    std::function<double()> now_s;
    std::function<void(double)> sleep_s;
  };
  ReopeningSource(Opener open, Backoff backoff, double frame_timeout_s, Clock clock = system_clock());

  Result<GrabStatus> grab(FrameBuffer& into, double timeout_s) override;
  std::string describe() const override;
  /// ok, opening or reopening (in X s, the last error); no allocation.
  SourceStatus status() const override;
  bool is_open() const { return source_ != nullptr; }
  std::uint64_t reopens() const { return reopens_; }
  /// Frames lost by every source opened so far (their frames_lost() added up).
  std::uint64_t frames_lost() const override;
  bool last_error_was_frame() const override { return last_error_was_frame_; }
  static Clock system_clock();

 private:
  Result<GrabStatus> failed(const std::string& why);

  Opener open_;
  Backoff backoff_;
  double frame_timeout_s_;
  Clock clock_;
  std::unique_ptr<FrameSource> source_;
  double next_attempt_s_ = 0;
  double last_frame_s_ = 0;
  std::string last_error_;
  std::uint64_t reopens_ = 0;
  std::uint64_t lost_by_closed_ = 0;  // frames_lost() of the sources already dropped
  bool ever_opened_ = false;
  bool last_error_was_frame_ = false;
};

}  // namespace cdpr::io
