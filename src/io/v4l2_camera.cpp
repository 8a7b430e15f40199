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

namespace cdpr::io {

namespace {

int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

std::string errno_text() { return std::strerror(errno); }

std::uint32_t fourcc_of(const std::string& name) {
  if (name == "mjpeg") return V4L2_PIX_FMT_MJPEG;
  if (name == "yuyv") return V4L2_PIX_FMT_YUYV;
  return 0;
}

std::string fourcc_text(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
  return s;
}

}  // namespace

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::open(const V4l2Options& options) {
  std::unique_ptr<V4l2Camera> cam(new V4l2Camera());
  if (auto r = cam->start(options); !r) return std::unexpected(r.error());
  return cam;
}

Result<void> V4l2Camera::start(const V4l2Options& o) {
  device_ = o.device;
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

  // Formats in order of preference; the driver may substitute another, which we then refuse.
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
    if (xioctl(fd_, VIDIOC_S_FMT, &fmt) == 0 && fmt.fmt.pix.pixelformat == want) {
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
  if (fourcc_ == 0) return fail(dev + ": none of the pixel formats " + tried + " is supported");
  if (fourcc_ == V4L2_PIX_FMT_YUYV && bytes_per_line_ < static_cast<std::uint32_t>(width_px_) * 2) {
    bytes_per_line_ = static_cast<std::uint32_t>(width_px_) * 2;
  }

  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(o.fps * 1000.0));
  if (xioctl(fd_, VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator != 0) {
    fps_ = static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
  }  // some drivers have a fixed rate: not an error

  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(o.buffer_count);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_REQBUFS, &req) != 0) return fail(dev + ": VIDIOC_REQBUFS: " + errno_text());
  if (req.count < 2) return fail(dev + ": driver gave only " + std::to_string(req.count) + " buffers");
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) return fail(dev + ": VIDIOC_QUERYBUF: " + errno_text());
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) return fail(dev + ": mmap: " + errno_text());
    maps_.push_back({p, b.length});
    if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) return fail(dev + ": VIDIOC_QBUF: " + errno_text());
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) != 0) return fail(dev + ": VIDIOC_STREAMON: " + errno_text());
  streaming_ = true;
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
  return buf;
}

Result<GrabStatus> V4l2Camera::grab(FrameBuffer& into, double timeout_s) {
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
  Result<void> converted;
  if (b.index >= maps_.size() || b.bytesused > maps_[b.index].length) {
    converted = fail(device_ + ": driver returned a bad buffer");
  } else if (b.flags & V4L2_BUF_FLAG_ERROR) {
    converted = fail(device_ + ": driver flagged a corrupt frame");
  } else {
    const auto* data = static_cast<const std::uint8_t*>(maps_[b.index].start);
    if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
      converted = decoder_.decode(std::span(data, b.bytesused), into);
    } else if (b.bytesused < bytes_per_line_ * static_cast<std::uint32_t>(height_px_)) {
      converted = fail(device_ + ": short YUYV frame (" + std::to_string(b.bytesused) + " bytes)");
    } else {
      converted = yuyv_to_ycbcr420(data, width_px_, height_px_, bytes_per_line_, limited_range_, into);
    }
  }
  // Driver timestamps are CLOCK_MONOTONIC when this flag says so (uvcvideo does); else now.
  if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
    into.capture_ns = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1'000'000'000 +
                      static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000;
  } else {
    into.capture_ns = monotonic_now_ns();
  }
  into.sequence = b.sequence;
  // Give the buffer back before reporting any conversion error: the stream must go on.
  if (xioctl(fd_, VIDIOC_QBUF, &b) != 0) return fail(device_ + ": VIDIOC_QBUF: " + errno_text());
  if (!converted) return std::unexpected(converted.error());
  return GrabStatus::frame;
}

}  // namespace cdpr::io
