// V4L2 webcam as a FrameSource: memory-mapped streaming (QUERYCAP, S_FMT with the preferred
// pixel formats in order -- MJPEG first, YUYV as fallback --, S_PARM for the frame rate,
// REQBUFS/QUERYBUF/mmap, QBUF/DQBUF with a poll timeout). The driver's buffer timestamp is
// kept (CLOCK_MONOTONIC ns), MJPEG is decoded with MjpegDecoder, YUYV converted to planes.
// A camera that errors or disappears is not fatal: ReopeningSource closes it and reopens it
// with the Backoff policy, reporting the error and its state.
// Threads: the capture thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"

namespace cdpr::io {

struct V4l2Options {
  std::string device = "/dev/video0";
  int width_px = 1920;
  int height_px = 1080;
  double fps = 30.0;
  std::vector<std::string> pixel_formats{"mjpeg", "yuyv"};  ///< preference order
  int buffer_count = 4;                                     ///< driver buffers to mmap
};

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

 private:
  struct Mapping {
    void* start;
    std::size_t length;
  };
  V4l2Camera() = default;
  Result<void> start(const V4l2Options& options);

  int fd_ = -1;
  std::string device_;
  std::uint32_t fourcc_ = 0;
  std::string format_name_;
  int width_px_ = 0, height_px_ = 0;
  std::uint32_t bytes_per_line_ = 0;
  bool limited_range_ = true;
  double fps_ = 0;
  bool streaming_ = false;
  std::vector<Mapping> maps_;
  MjpegDecoder decoder_;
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
  bool ever_opened_ = false;
};

}  // namespace cdpr::io
