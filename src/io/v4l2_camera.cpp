#include "cdpr/io/v4l2_camera.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "cdpr/io/yuv.hpp"
#include "v4l2_ioctl.hpp"

namespace cdpr::io {

using detail::fourcc_text;
using detail::xioctl;

namespace {

std::string errno_text() { return std::strerror(errno); }

std::uint32_t fourcc_of(const std::string& name) {
  if (name == "mjpeg") return V4L2_PIX_FMT_MJPEG;
  if (name == "yuyv") return V4L2_PIX_FMT_YUYV;
  return 0;
}

}  // namespace

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::open(const V4l2Options& options) {
  std::unique_ptr<V4l2Camera> cam(new V4l2Camera());
  if (auto r = cam->start(options); !r) return std::unexpected(r.error());
  return cam;
}

Result<void> V4l2Camera::start(const V4l2Options& o) {
  device_ = o.device;
  asked_ = o;
  const std::string& dev = o.device;
  struct stat st{};
  if (::stat(dev.c_str(), &st) != 0) return fail(dev + ": " + errno_text());
  if (!S_ISCHR(st.st_mode)) return fail(dev + ": not a device");
  fd_ = ::open(dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return fail(dev + ": " + errno_text());

  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) return fail(dev + ": not a V4L2 device (VIDIOC_QUERYCAP: " + errno_text() + ")");
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) return fail(dev + ": not a video capture device");
  if (!(caps & V4L2_CAP_STREAMING)) return fail(dev + ": does not support streaming I/O");

  if (auto r = negotiate_format(o); !r) return r;
  negotiate_rate(o.fps);
  // Controls before streaming: some cameras take exposure changes only between streams.
  if (auto r = apply_controls(o.controls); !r) return r;
  if (auto r = map_buffers(o.buffer_count); !r) return r;
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) return fail(dev + ": VIDIOC_STREAMON: " + errno_text());
  streaming_ = true;
  return {};
}

Result<void> V4l2Camera::negotiate_format(const V4l2Options& o) {
  // Formats in order of preference; the driver may substitute another, which we then refuse.
  // The size it may adjust (the nearest mode it has): what it gave is what we stream.
  std::string tried;
  for (const auto& name : o.pixel_formats) {
    const std::uint32_t want = fourcc_of(name);
    if (want == 0) return fail("unknown pixel format '" + name + "'");
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<std::uint32_t>(o.width_px);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(o.height_px);
    fmt.fmt.pix.pixelformat = want;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    const bool set = xioctl(fd_, VIDIOC_S_FMT, &fmt) == 0;
    if (!set && errno != EINVAL) {
      // Not "format unsupported" but the device refusing any change: say which, or a camera
      // another program streams from reads as one without MJPEG and YUYV.
      if (errno == EBUSY) return fail(device_ + ": VIDIOC_S_FMT: " + errno_text() + " (is another program using the camera?)");
      return fail(device_ + ": VIDIOC_S_FMT: " + errno_text());
    }
    if (set && fmt.fmt.pix.pixelformat == want) {
      fourcc_ = want;
      format_name_ = fourcc_text(want);
      width_px_ = static_cast<int>(fmt.fmt.pix.width);
      height_px_ = static_cast<int>(fmt.fmt.pix.height);
      bytes_per_line_ = fmt.fmt.pix.bytesperline;
      // YUV quantization default is limited range (V4L2 spec); JPEG is full range anyway.
      limited_range_ = fmt.fmt.pix.quantization != V4L2_QUANTIZATION_FULL_RANGE;
      break;
    }
    tried += (tried.empty() ? "" : ", ") + name;
  }
  if (fourcc_ == 0) return fail(device_ + ": none of the pixel formats " + tried + " is supported");
  if (fourcc_ == V4L2_PIX_FMT_YUYV && bytes_per_line_ < static_cast<std::uint32_t>(width_px_) * 2) {
    bytes_per_line_ = static_cast<std::uint32_t>(width_px_) * 2;
  }
  return {};
}

void V4l2Camera::negotiate_rate(double fps) {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(fps * 1000.0));
  // The driver picks its nearest interval and says which; a driver that cannot set the rate
  // (fixed-rate cameras) may still report it through G_PARM. Neither is an error.
  bool known = xioctl(fd_, VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator != 0;
  if (!known) {
    parm = {};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    known = xioctl(fd_, VIDIOC_G_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator != 0;
  }
  if (known) {
    fps_ = static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
  }
}

Result<void> V4l2Camera::map_buffers(int count) {
  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(count);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  // The driver may give more or fewer than asked: req.count is what there is.
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) != 0) return fail(device_ + ": VIDIOC_REQBUFS: " + errno_text());
  if (req.count < 2) return fail(device_ + ": driver gave only " + std::to_string(req.count) + " buffers");
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) return fail(device_ + ": VIDIOC_QUERYBUF: " + errno_text());
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) return fail(device_ + ": mmap: " + errno_text());
    maps_.push_back({p, b.length});
    if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) return fail(device_ + ": VIDIOC_QBUF: " + errno_text());
  }
  return {};
}

V4l2Camera::~V4l2Camera() {
  if (streaming_) {
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const auto& m : maps_) ::munmap(m.start, m.length);
  if (fd_ >= 0) ::close(fd_);
}

std::string V4l2Camera::describe() const {
  // snprintf rather than operator+ chains: GCC 12 emits a false -Wrestrict on those (PR105329).
  char buf[256];
  std::snprintf(buf, sizeof buf, "v4l2 %s %dx%d %s %.0f fps", device_.c_str(), width_px_, height_px_,
                format_name_.c_str(), fps_);
  std::string s = buf;
  // The driver chose the nearest mode it has: say so when that is not what was asked.
  if (width_px_ != asked_.width_px || height_px_ != asked_.height_px || std::abs(fps_ - asked_.fps) > 0.5) {
    std::snprintf(buf, sizeof buf, " (asked %dx%d %.0f fps)", asked_.width_px, asked_.height_px, asked_.fps);
    s += buf;
  }
  return s;
}

std::uint32_t V4l2Camera::bytes_per_line() const { return fourcc_ == V4L2_PIX_FMT_YUYV ? bytes_per_line_ : 0; }

// capture thread
Result<GrabStatus> V4l2Camera::grab(FrameBuffer& into, double timeout_s) {
  last_error_was_frame_ = false;
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, timeout_s <= 0 ? 0 : static_cast<int>(std::ceil(timeout_s * 1000.0)));
  if (r < 0) {
    if (errno == EINTR) return GrabStatus::timeout;
    return fail(device_ + ": poll: " + errno_text());
  }
  if (r == 0) return GrabStatus::timeout;
  if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) return fail(device_ + ": camera stopped (disconnected?)");

  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_DQBUF, &b) != 0) {
    if (errno == EAGAIN) return GrabStatus::timeout;
    return fail(device_ + ": VIDIOC_DQBUF: " + errno_text());
  }
  const Result<void> converted = convert(b, into);
  // Driver timestamps are CLOCK_MONOTONIC when this flag says so (uvcvideo does); else now.
  if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
    into.capture_ns = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1'000'000'000 +
                      static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000;
  } else {
    into.capture_ns = monotonic_now_ns();
  }
  into.sequence = b.sequence;
  count_sequence(b.sequence);
  // Give the buffer back before reporting any conversion error: the stream must go on.
  if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) return fail(device_ + ": VIDIOC_QBUF: " + errno_text());
  if (!converted) {
    last_error_was_frame_ = true;  // this frame was bad; the camera is fine
    return std::unexpected(converted.error());
  }
  return GrabStatus::frame;
}

Result<void> V4l2Camera::convert(const v4l2_buffer& b, FrameBuffer& into) {
  if (b.index >= maps_.size() || b.bytesused > maps_[b.index].length) return fail(device_ + ": driver returned a bad buffer");
  if (b.flags & V4L2_BUF_FLAG_ERROR) return fail(device_ + ": driver flagged a corrupt frame");
  const auto* data = static_cast<const std::uint8_t*>(maps_[b.index].start);
  if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
    if (compressed_copy_ != nullptr) compressed_copy_->assign(data, data + b.bytesused);
    return decoder_.decode(std::span(data, b.bytesused), into);
  }
  if (b.bytesused < bytes_per_line_ * static_cast<std::uint32_t>(height_px_)) {
    return fail(device_ + ": short YUYV frame (" + std::to_string(b.bytesused) + " bytes)");
  }
  return yuyv_to_ycbcr420(data, width_px_, height_px_, bytes_per_line_, limited_range_, into);
}

// A gap in the driver's sequence numbers is frames it could not deliver (no free buffer, or
// lost on the bus). A number going back (a driver restarting its count) resynchronises.
void V4l2Camera::count_sequence(std::uint32_t sequence) {
  const std::uint32_t gap = sequence - expected_sequence_;  // modulo 2^32: wraps are fine
  if (gap < 0x8000'0000u) frames_lost_ += gap;
  expected_sequence_ = sequence + 1;
}

}  // namespace cdpr::io
