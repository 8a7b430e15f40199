// The emulated camera's format, frame-rate and buffer ioctls, as uvcvideo + videobuf2 answer
// them (fake_uvc). Threads: any; mu_ held by the caller of the *_locked functions.
#include <cerrno>
#include <cstring>
#include <algorithm>

#include "fake_uvc_device.hpp"
#include "fake_uvc_modes.hpp"

namespace cdpr::test::fake_uvc {

namespace {
int error(int e) {
  errno = e;
  return -1;
}

void copy_text(std::uint8_t* dst, std::size_t size, const char* src) {
  std::strncpy(reinterpret_cast<char*>(dst), src, size - 1);
  dst[size - 1] = 0;
}

std::vector<std::uint32_t> formats_of(const std::vector<Mode>& modes) {
  std::vector<std::uint32_t> out;
  for (const Mode& m : modes) {
    if (std::find(out.begin(), out.end(), m.fourcc) == out.end()) out.push_back(m.fourcc);
  }
  return out;
}

const Mode* mode_at(const std::vector<Mode>& modes, std::uint32_t fourcc, std::uint32_t index) {
  for (const Mode& m : modes) {
    if (m.fourcc == fourcc && index-- == 0) return &m;
  }
  return nullptr;
}

void querycap(v4l2_capability* c) {
  std::memset(c, 0, sizeof *c);
  copy_text(c->driver, sizeof c->driver, "uvcvideo");
  copy_text(c->card, sizeof c->card, "HD Pro Webcam C920");
  copy_text(c->bus_info, sizeof c->bus_info, "usb-0000:00:14.0-1");
  c->version = 0x060100;
  c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_EXT_PIX_FORMAT;
  c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
}
}  // namespace

int Device::ioctl(int fd, unsigned long request, void* arg) {
  std::unique_lock lock(mu_);
  advance_locked(clock_ns_locked());
  const auto it = files_.find(fd);
  if (it == files_.end()) return error(EBADF);  // closed by another thread meanwhile
  const OpenFile f = it->second;
  if (f.generation != generation_ || !present_) return error(ENODEV);
  if (arg == nullptr) return error(EFAULT);
  switch (request) {
    case VIDIOC_QUERYCAP: querycap(static_cast<v4l2_capability*>(arg)); return 0;
    case VIDIOC_ENUM_FMT:
    case VIDIOC_ENUM_FRAMESIZES:
    case VIDIOC_ENUM_FRAMEINTERVALS:
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT:
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: return format_ioctl_locked(request, arg);
    case VIDIOC_REQBUFS:
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: return buffer_ioctl_locked(fd, request, arg);
    case VIDIOC_DQBUF: return dqbuf_locked(lock, f, static_cast<v4l2_buffer*>(arg));
    case VIDIOC_QUERYCTRL:
    case VIDIOC_QUERYMENU:
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL:
    case VIDIOC_G_EXT_CTRLS:
    case VIDIOC_S_EXT_CTRLS:
    case VIDIOC_TRY_EXT_CTRLS: return control_ioctl_locked(request, arg);
    default: return error(ENOTTY);
  }
}

int Device::format_ioctl_locked(unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_ENUM_FMT: {
      auto* d = static_cast<v4l2_fmtdesc*>(arg);
      const auto formats = formats_of(cfg_.modes);
      if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= formats.size()) return error(EINVAL);
      const std::uint32_t index = d->index;
      std::memset(d, 0, sizeof *d);
      d->index = index;
      d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      d->pixelformat = formats[index];
      const bool mjpg = d->pixelformat == V4L2_PIX_FMT_MJPEG;
      d->flags = mjpg ? V4L2_FMT_FLAG_COMPRESSED : 0;
      copy_text(d->description, sizeof d->description, mjpg ? "Motion-JPEG" : "YUYV 4:2:2");
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* s = static_cast<v4l2_frmsizeenum*>(arg);
      const Mode* m = mode_at(cfg_.modes, s->pixel_format, s->index);
      if (m == nullptr) return error(EINVAL);
      s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
      s->discrete = {static_cast<std::uint32_t>(m->width_px), static_cast<std::uint32_t>(m->height_px)};
      return 0;
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto* e = static_cast<v4l2_frmivalenum*>(arg);
      for (const Mode& m : cfg_.modes) {
        if (m.fourcc != e->pixel_format || m.width_px != static_cast<int>(e->width) ||
            m.height_px != static_cast<int>(e->height)) {
          continue;
        }
        if (e->index >= m.intervals.size()) return error(EINVAL);
        e->type = V4L2_FRMIVAL_TYPE_DISCRETE;
        e->discrete = {m.intervals[e->index].numerator, m.intervals[e->index].denominator};
        return 0;
      }
      return error(EINVAL);
    }
    case VIDIOC_G_FMT: return g_fmt_locked(static_cast<v4l2_format*>(arg));
    case VIDIOC_S_FMT: return s_fmt_locked(static_cast<v4l2_format*>(arg), false);
    case VIDIOC_TRY_FMT: return s_fmt_locked(static_cast<v4l2_format*>(arg), true);
    case VIDIOC_G_PARM: return parm_locked(static_cast<v4l2_streamparm*>(arg), false);
    default: return parm_locked(static_cast<v4l2_streamparm*>(arg), true);
  }
}

std::uint32_t Device::sizeimage_locked() const {
  const Mode& m = cfg_.modes[mode_index_];
  // MJPG: the C920's dwMaxVideoFrameBufferSize is w*h*2, far more than a frame needs.
  if (m.fourcc == V4L2_PIX_FMT_MJPEG) return static_cast<std::uint32_t>(m.width_px * m.height_px * 2);
  return bytes_per_line_ * static_cast<std::uint32_t>(m.height_px);
}

int Device::g_fmt_locked(v4l2_format* f) const {
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return error(EINVAL);
  const Mode& m = cfg_.modes[mode_index_];
  std::memset(&f->fmt.pix, 0, sizeof f->fmt.pix);
  f->fmt.pix.width = static_cast<std::uint32_t>(m.width_px);
  f->fmt.pix.height = static_cast<std::uint32_t>(m.height_px);
  f->fmt.pix.pixelformat = m.fourcc;
  f->fmt.pix.field = V4L2_FIELD_NONE;
  f->fmt.pix.bytesperline = bytes_per_line_;
  f->fmt.pix.sizeimage = sizeimage_locked();
  f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
  return 0;
}

int Device::s_fmt_locked(v4l2_format* f, bool try_only) {
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return error(EINVAL);
  if (!try_only && !buffers_.empty()) return error(EBUSY);  // formats are fixed once buffers exist
  const std::size_t previous = mode_index_;
  const std::uint32_t previous_bpl = bytes_per_line_;
  mode_index_ = nearest_mode(cfg_.modes, f->fmt.pix.pixelformat, static_cast<int>(f->fmt.pix.width),
                             static_cast<int>(f->fmt.pix.height));
  const Mode& m = cfg_.modes[mode_index_];
  bytes_per_line_ = m.fourcc == V4L2_PIX_FMT_YUYV ? static_cast<std::uint32_t>(m.width_px) * 2 + cfg_.yuyv_row_padding_bytes : 0;
  g_fmt_locked(f);
  if (try_only) {
    mode_index_ = previous;
    bytes_per_line_ = previous_bpl;
  } else {
    interval_ = m.intervals.front();  // a new format starts at its default rate (uvcvideo)
  }
  return 0;
}

int Device::parm_locked(v4l2_streamparm* p, bool set) {
  if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return error(EINVAL);
  if (set) {
    if (streaming_) return error(EBUSY);
    const v4l2_fract want = p->parm.capture.timeperframe;
    interval_ = nearest_interval(cfg_.modes[mode_index_], {want.numerator, want.denominator});
  }
  std::memset(&p->parm, 0, sizeof p->parm);
  p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
  p->parm.capture.timeperframe = {interval_.numerator, interval_.denominator};
  p->parm.capture.readbuffers = 0;
  return 0;
}

int Device::buffer_ioctl_locked(int fd, unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_REQBUFS: return reqbufs_locked(fd, static_cast<v4l2_requestbuffers*>(arg));
    case VIDIOC_STREAMON:
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return error(EINVAL);
      return streamon_locked(fd);
    case VIDIOC_STREAMOFF:
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return error(EINVAL);
      if (fd != owner_fd_) return error(EBUSY);
      streamoff_locked();
      return 0;
    default: break;
  }
  auto* b = static_cast<v4l2_buffer*>(arg);
  if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP || b->index >= buffers_.size()) {
    return error(EINVAL);
  }
  if (fd != owner_fd_) return error(EBUSY);
  if (request == VIDIOC_QUERYBUF) {
    fill_buffer_locked(b->index, b);
    return 0;
  }
  Buffer& buf = buffers_[b->index];  // VIDIOC_QBUF
  if (buf.state != Buffer::State::dequeued) return error(EINVAL);  // queued twice
  buf.state = Buffer::State::queued;
  queued_.push_back(b->index);
  fill_buffer_locked(b->index, b);
  return 0;
}

int Device::reqbufs_locked(int fd, v4l2_requestbuffers* r) {
  if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP) return error(EINVAL);
  if (owner_fd_ >= 0 && fd != owner_fd_) return error(EBUSY);
  if (streaming_) return error(EBUSY);
  queued_.clear();
  done_.clear();
  buffers_.clear();
  owner_fd_ = -1;
  if (r->count == 0) return 0;
  r->count = std::clamp(r->count, cfg_.min_buffers, cfg_.max_buffers);
  for (std::uint32_t i = 0; i < r->count; ++i) {
    Buffer b;
    b.memory = std::make_shared<BufferMemory>(sizeimage_locked());
    if (b.memory->data == nullptr) return error(ENOMEM);
    buffers_.push_back(std::move(b));
  }
  r->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
  owner_fd_ = fd;
  return 0;
}

void Device::fill_buffer_locked(std::uint32_t index, v4l2_buffer* b) const {
  const Buffer& buf = buffers_[index];
  std::memset(b, 0, sizeof *b);
  b->index = index;
  b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b->memory = V4L2_MEMORY_MMAP;
  b->length = static_cast<std::uint32_t>(buf.memory->length);
  b->m.offset = static_cast<std::uint32_t>(index * buf.memory->length);
  b->field = V4L2_FIELD_NONE;
  b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  if (buf.state == Buffer::State::queued) b->flags |= V4L2_BUF_FLAG_QUEUED;
  if (buf.state == Buffer::State::done) b->flags |= V4L2_BUF_FLAG_DONE;
  for (const auto& [addr, mem] : mappings_) {
    if (mem == buf.memory) b->flags |= V4L2_BUF_FLAG_MAPPED;
  }
}

int Device::dqbuf_locked(std::unique_lock<std::mutex>& lock, const OpenFile& f, v4l2_buffer* b) {
  if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) return error(EINVAL);
  const bool nonblocking = f.nonblocking;
  const std::uint64_t generation = f.generation;
  for (;;) {
    if (generation != generation_ || !present_) return error(ENODEV);
    if (!streaming_) return error(EINVAL);
    if (pending_eio_) {
      pending_eio_ = false;
      return error(EIO);
    }
    if (!done_.empty()) break;
    if (nonblocking) return error(EAGAIN);
    wait_locked(lock, next_event_ns_locked());
    advance_locked(clock_ns_locked());
  }
  const std::uint32_t index = done_.front();
  done_.pop_front();
  Buffer& buf = buffers_[index];
  buf.state = Buffer::State::dequeued;
  fill_buffer_locked(index, b);
  b->bytesused = buf.bytes_used;
  b->flags |= buf.flags;
  b->sequence = static_cast<std::uint32_t>(buf.sequence);
  b->timestamp.tv_sec = buf.timestamp_ns / 1'000'000'000;
  b->timestamp.tv_usec = (buf.timestamp_ns % 1'000'000'000) / 1000;
  ++stats_.dqbufs;
  return 0;
}

int Device::streamon_locked(int fd) {
  if (fd != owner_fd_ || buffers_.empty()) return error(EINVAL);
  if (streaming_) return 0;
  streaming_ = true;
  next_sequence_ = 0;  // uvcvideo restarts the count with every stream
  stall_until_ns_ = 0;  // a hung camera recovers when its stream is restarted
  next_due_ns_ = clock_ns_locked() + interval_ns_locked();
  return 0;
}

void Device::streamoff_locked() {
  // STREAMOFF returns every buffer to the application, filled or not (videobuf2).
  streaming_ = false;
  queued_.clear();
  done_.clear();
  for (Buffer& b : buffers_) b.state = Buffer::State::dequeued;
  changed_.notify_all();
}

}  // namespace cdpr::test::fake_uvc
