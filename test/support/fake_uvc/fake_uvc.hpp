// An emulated C920-class UVC webcam at the system-call seam, for tests: while a FakeUvc exists,
// open/close/ioctl/mmap/munmap/poll/select/read/stat on its device path are answered here (the
// functions are defined in the test executable, fake_uvc_syscalls.cpp, and forward every other
// file descriptor and path to libc), so the real V4l2Camera runs unmodified against it.
//
// What it emulates (V4L2 API, as uvcvideo and a Logitech C920 behave): QUERYCAP, ENUM_FMT /
// ENUM_FRAMESIZES / ENUM_FRAMEINTERVALS, S_FMT / S_PARM that adjust to the nearest mode,
// REQBUFS clamped to a range, mmap'ed buffers, QBUF/DQBUF with monotonic timestamps and
// sequence numbers (a frame due while no buffer is queued is dropped: a sequence gap), EAGAIN,
// controls with auto/manual quirks, MJPEG without DHT, and faults on cue (unplug and replug,
// EIO, stall, halved frame rate, frames cut short or with garbage after EOI).
//
// Time: a virtual clock (default; waiting in poll advances it, so 10,000 frames take no real
// time) or the real CLOCK_MONOTONIC. Timestamps are in that clock's domain.
// Threads: any thread may call the emulated system calls and the FakeUvc methods (one mutex).
// One FakeUvc at a time per process.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace cdpr::test::fake_uvc {

struct Interval {
  std::uint32_t numerator, denominator;  ///< seconds per frame = numerator / denominator
};

struct Mode {
  std::uint32_t fourcc;  ///< V4L2_PIX_FMT_MJPEG or V4L2_PIX_FMT_YUYV
  int width_px, height_px;
  std::vector<Interval> intervals;  ///< fastest first; the first is the mode's default
};

/// The C920's modes (a subset of its descriptors): MJPG up to 1920x1080 at 30 fps, YUYV
/// 640x480 at 30, 1280x720 at 10, 1920x1080 only at 5 fps.
std::vector<Mode> c920_modes();

/// What the device is about to send.
struct FrameRequest {
  std::uint32_t fourcc;
  int width_px, height_px;
  std::uint32_t bytes_per_line;  ///< YUYV row pitch (0 for MJPG)
  std::uint64_t sequence;
  std::int64_t timestamp_ns;
};
/// Writes one frame's payload into `out` (a JPEG for MJPG, packed YUYV rows of
/// bytes_per_line for YUYV) and returns the bytes written (at most out.size()). Called on the
/// thread that waits for the frame, with the device locked: it may do file I/O and render, but
/// must not call the emulated device's descriptors or the FakeUvc.
using FrameCallback = std::function<std::size_t(const FrameRequest&, std::span<std::uint8_t> out)>;

enum class Fault {
  unplug,             ///< device gone (ENODEV on open fds, ENOENT on open) until replug
  eio,                ///< the next DQBUF fails with EIO
  stall,              ///< no frames for `seconds` (or until the stream is restarted)
  halve_rate,         ///< frame interval doubles (low light, exposure_dynamic_framerate)
  drop,               ///< `count` frames lost on the bus: the sequence jumps
  cut_short,          ///< this frame's payload ends `count` bytes early (no EOI)
  garbage_after_eoi,  ///< `count` bytes of junk after this frame's EOI
  flag_error,         ///< this frame comes with V4L2_BUF_FLAG_ERROR
};

struct Cue {
  std::uint64_t at_sequence;  ///< when the frame with this sequence number is due
  Fault fault;
  double seconds = 0;  ///< stall: its length; unplug: replug after this long (0 = replug())
  std::uint32_t count = 0;
};

struct Config {
  std::string path = "/dev/video-fake0";
  std::vector<Mode> modes = c920_modes();
  /// REQBUFS gives a count clamped into [min_buffers, max_buffers] (uvcvideo: up to 32).
  std::uint32_t min_buffers = 2, max_buffers = 32;
  /// YUYV bytesperline = width * 2 + this (some bridges pad rows).
  std::uint32_t yuyv_row_padding_bytes = 0;
  /// Remove the DHT segments from every MJPEG frame (a C920 sends none).
  bool strip_dht = true;
  bool virtual_clock = true;
  /// Controls this camera lacks (V4L2_CID_*): QUERYCTRL/G_CTRL/S_CTRL give EINVAL.
  std::vector<std::uint32_t> missing_controls;
  /// errno when setting a manual control while its auto mode is on (EBUSY: the camera stalls
  /// the request; EACCES: newer uvcvideo; 0: accepted and ignored, as the V4L2 spec allows).
  int inactive_set_errno = 16;  // EBUSY
  FrameCallback frames;  ///< default: a mid-grey frame
};

struct Stats {
  int open_fds = 0;             ///< descriptors open on the device now
  int live_mappings = 0;        ///< mmap'ed buffers not yet munmap'ed
  std::uint64_t opens = 0;      ///< successful open() calls
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;  ///< due while no buffer was queued (or cue drop)
  std::uint64_t dqbufs = 0;
  std::uint32_t buffers = 0;    ///< buffers allocated by the last REQBUFS
  bool streaming = false;
};

class Device;

class FakeUvc {
 public:
  explicit FakeUvc(Config config);
  ~FakeUvc();
  FakeUvc(const FakeUvc&) = delete;
  FakeUvc& operator=(const FakeUvc&) = delete;

  void cue(const Cue& c);
  void unplug();
  void replug();
  /// The emulated clock (virtual or real), ns; advance_ns moves a virtual clock only.
  std::int64_t now_ns() const;
  void advance_ns(std::int64_t ns);
  Stats stats() const;
  /// A control's current value (V4L2_CID_*), for tests to read what the camera holds.
  std::int32_t control(std::uint32_t id) const;
  /// The format and interval last set (what the camera streams).
  Mode current_mode() const;
  std::uint32_t bytes_per_line() const;

 private:
  std::shared_ptr<Device> device_;
};

// ---- frame payload helpers (fake_uvc_frames.cpp) ----

/// `jpeg` without its DHT segments (the decoder must use the standard tables).
std::vector<std::uint8_t> strip_dht(std::span<const std::uint8_t> jpeg);
bool has_dht(std::span<const std::uint8_t> jpeg);
/// Packed YUYV (limited range BT.601, as webcams send) from a JPEG, rows of bytes_per_line.
std::vector<std::uint8_t> jpeg_to_yuyv(std::span<const std::uint8_t> jpeg, std::uint32_t bytes_per_line);
/// Serves the JPEGs in turn (MJPG as they are; YUYV converted once per image and pitch).
/// Each must have the size of the mode being streamed.
FrameCallback jpeg_frames(std::vector<std::vector<std::uint8_t>> jpegs);
/// Reads the JPEG files and serves them in turn (jpeg_frames); throws if one is unreadable.
FrameCallback jpeg_files(const std::vector<std::string>& paths);

}  // namespace cdpr::test::fake_uvc
