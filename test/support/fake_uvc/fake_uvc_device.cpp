// The emulated camera's descriptors, clock, frame production, faults and poll (fake_uvc).
// Threads: any; every entry point takes mu_.
#include "fake_uvc_device.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <limits>

#include "fake_uvc_modes.hpp"
#include "fake_uvc_real.hpp"

namespace cdpr::test::fake_uvc {

namespace {
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kMs = 1'000'000;

std::size_t page_round(std::size_t n) { return (n + 4095) / 4096 * 4096; }

std::size_t grey_frame(const FrameRequest& r, std::span<std::uint8_t> out);
}  // namespace

BufferMemory::BufferMemory(std::size_t len) : length(page_round(len)) {
  void* p = real::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  data = p == MAP_FAILED ? nullptr : static_cast<std::uint8_t*>(p);
}

BufferMemory::~BufferMemory() {
  if (data != nullptr) real::munmap(data, length);
}

Device::Device(Config config) : cfg_(std::move(config)) {
  if (!cfg_.frames) cfg_.frames = grey_frame;
  mode_index_ = 0;
  interval_ = cfg_.modes.front().intervals.front();
  const Mode& m = cfg_.modes.front();
  bytes_per_line_ = m.fourcc == V4L2_PIX_FMT_YUYV ? static_cast<std::uint32_t>(m.width_px) * 2 + cfg_.yuyv_row_padding_bytes : 0;
  init_controls();
}

Device::~Device() {
  for (auto& [fd, f] : files_) real::close(fd);
}

bool Device::is_path(const char* path) const { return cfg_.path == path; }

bool Device::is_fd(int fd) const {
  std::lock_guard lock(fds_mu_);
  return files_.count(fd) != 0;
}

bool Device::present() const {
  std::lock_guard lock(mu_);
  return present_;
}

int Device::open_fd(int flags) {
  std::lock_guard lock(mu_);
  advance_locked(clock_ns_locked());
  if (!present_) {
    errno = ENOENT;  // the device node is gone while unplugged
    return -1;
  }
  // A real descriptor (of /dev/null) reserves the number, so it never collides with a real file.
  const int fd = real::open("/dev/null", O_RDWR | (flags & O_CLOEXEC), 0);
  if (fd < 0) return -1;
  std::lock_guard fds_lock(fds_mu_);
  files_[fd] = OpenFile{generation_, (flags & O_NONBLOCK) != 0};
  ++stats_.opens;
  return fd;
}

int Device::close_fd(int fd) {
  std::lock_guard lock(mu_);
  {
    std::lock_guard fds_lock(fds_mu_);
    files_.erase(fd);
  }
  if (fd == owner_fd_) {
    // Closing the streaming descriptor stops the stream and frees the driver's buffers
    // (memory still mapped stays valid until munmap, as with the kernel).
    streamoff_locked();
    buffers_.clear();
    owner_fd_ = -1;
  }
  return real::close(fd);
}

void* Device::mmap(int fd, std::size_t length, off_t offset) {
  std::lock_guard lock(mu_);
  const auto it = files_.find(fd);
  if (it == files_.end() || it->second.generation != generation_ || !present_) {
    errno = it == files_.end() ? EBADF : ENODEV;
    return MAP_FAILED;
  }
  for (const Buffer& b : buffers_) {
    const auto index = static_cast<std::size_t>(&b - buffers_.data());
    if (static_cast<std::size_t>(offset) == index * b.memory->length && length <= b.memory->length) {
      mappings_.emplace(b.memory->data, b.memory);
      return b.memory->data;
    }
  }
  errno = EINVAL;
  return MAP_FAILED;
}

bool Device::munmap(void* addr, int* result) {
  std::lock_guard lock(mu_);
  auto it = mappings_.find(addr);
  if (it == mappings_.end()) return false;
  mappings_.erase(it);
  *result = 0;
  return true;
}

std::int64_t Device::clock_ns_locked() const {
  if (cfg_.virtual_clock) return virtual_now_ns_;
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t Device::interval_ns_locked() const { return interval_ns(interval_) * rate_divisor_; }

std::int64_t Device::next_event_ns_locked() const {
  if (!present_) return replug_at_ns_ > 0 ? replug_at_ns_ : kNever;
  if (!streaming_) return kNever;
  if (stall_until_ns_ <= next_due_ns_) return next_due_ns_;
  const std::int64_t iv = interval_ns_locked();
  return next_due_ns_ + (stall_until_ns_ - next_due_ns_ + iv - 1) / iv * iv;
}

// Produces every frame due by now_ns (and replugs a device whose time has come).
void Device::advance_locked(std::int64_t now_ns) {
  if (!present_ && replug_at_ns_ > 0 && now_ns >= replug_at_ns_) {
    present_ = true;
    replug_at_ns_ = 0;
  }
  while (present_ && streaming_) {
    const std::int64_t due = next_event_ns_locked();
    if (due > now_ns) break;
    next_due_ns_ = due;
    produce_locked(due);
    next_due_ns_ += interval_ns_locked();
  }
}

void Device::produce_locked(std::int64_t due_ns) {
  std::uint32_t flags = 0;
  int cut = 0, garbage = 0;
  for (auto it = cues_.begin(); it != cues_.end();) {
    if (it->at_sequence != next_sequence_) {
      ++it;
      continue;
    }
    const Cue c = *it;
    it = cues_.erase(it);
    apply_cue_locked(c, due_ns, &flags, &cut, &garbage);
    if (!present_ || stall_until_ns_ > due_ns) return;  // unplugged or stalled: no frame now
  }
  if (queued_.empty()) {
    // No buffer to fill: the frame is lost, its sequence number skipped (uvcvideo).
    ++stats_.frames_dropped;
    ++next_sequence_;
    return;
  }
  const std::uint32_t index = queued_.front();
  queued_.pop_front();
  Buffer& b = buffers_[index];
  const Mode& m = cfg_.modes[mode_index_];
  // On the real clock a frame produced late (its consumer was busy) shows the scene as it is
  // now, so it is stamped now: content and timestamp agree, as for an exposure. The virtual
  // clock produces every frame at its due time.
  const std::int64_t stamp_ns = cfg_.virtual_clock ? due_ns : std::max(due_ns, clock_ns_locked());
  const FrameRequest req{m.fourcc, m.width_px, m.height_px, bytes_per_line_, next_sequence_, stamp_ns};
  scratch_.resize(sizeimage_locked());
  std::size_t n = std::min(cfg_.frames(req, scratch_), scratch_.size());
  std::span<const std::uint8_t> payload(scratch_.data(), n);
  std::vector<std::uint8_t> stripped;
  if (m.fourcc == V4L2_PIX_FMT_MJPEG && cfg_.strip_dht) {
    stripped = strip_dht(payload);
    payload = stripped;
  }
  n = std::min(payload.size(), b.memory->length);
  std::memcpy(b.memory->data, payload.data(), n);
  if (cut > 0) n -= std::min(n, static_cast<std::size_t>(cut));
  for (int i = 0; i < garbage && n < b.memory->length; ++i) b.memory->data[n++] = static_cast<std::uint8_t>(0x5a ^ i);
  b.bytes_used = static_cast<std::uint32_t>(n);
  b.flags = flags;
  b.sequence = next_sequence_++;
  b.timestamp_ns = stamp_ns;
  b.state = Buffer::State::done;
  done_.push_back(index);
  ++stats_.frames_sent;
  changed_.notify_all();
}

void Device::apply_cue_locked(const Cue& c, std::int64_t due_ns, std::uint32_t* flags, int* cut, int* garbage) {
  switch (c.fault) {
    case Fault::unplug:
      set_present_locked(false);
      if (c.seconds > 0) replug_at_ns_ = due_ns + static_cast<std::int64_t>(c.seconds * 1e9);
      break;
    case Fault::eio: pending_eio_ = true; break;
    case Fault::stall: stall_until_ns_ = due_ns + static_cast<std::int64_t>(c.seconds * 1e9); break;
    case Fault::halve_rate: rate_divisor_ *= 2; break;
    case Fault::drop:
      next_sequence_ += c.count;
      stats_.frames_dropped += c.count;
      break;
    case Fault::cut_short: *cut = static_cast<int>(c.count); break;
    case Fault::garbage_after_eoi: *garbage = static_cast<int>(c.count); break;
    case Fault::flag_error: *flags |= V4L2_BUF_FLAG_ERROR; break;
  }
}

void Device::set_present_locked(bool present) {
  if (present == present_) return;
  present_ = present;
  if (!present) {
    // Unplugged: every open descriptor is dead for good (ENODEV), the stream and the driver's
    // buffers are gone (mapped memory stays valid until munmap).
    ++generation_;
    streaming_ = false;
    queued_.clear();
    done_.clear();
    buffers_.clear();
    owner_fd_ = -1;
    replug_at_ns_ = 0;
  }
  changed_.notify_all();
}

short Device::events_locked(int fd) {
  const OpenFile& f = files_.at(fd);
  // An unregistered video device polls as everything-and-error (v4l2_poll).
  if (f.generation != generation_ || !present_) return POLLERR | POLLHUP | POLLIN | POLLOUT | POLLPRI;
  if (fd != owner_fd_ || !streaming_) return POLLERR;  // vb2_poll: not streaming
  if (!done_.empty() || pending_eio_) return POLLIN | POLLRDNORM;
  return 0;
}

// Waits (virtual: jumps) until until_ns or a change; real waits are sliced so real descriptors
// in the same poll set are looked at again.
void Device::wait_locked(std::unique_lock<std::mutex>& lock, std::int64_t until_ns) {
  if (cfg_.virtual_clock) {
    if (until_ns != kNever) {
      virtual_now_ns_ = std::max(virtual_now_ns_, until_ns);
      return;
    }
    changed_.wait_for(lock, std::chrono::milliseconds(10));
    return;
  }
  const std::int64_t slice = std::min(until_ns - clock_ns_locked(), 20 * kMs);
  if (slice > 0) changed_.wait_for(lock, std::chrono::nanoseconds(slice));
}

int Device::poll(pollfd* fds, nfds_t n, int timeout_ms) {
  std::unique_lock lock(mu_);
  const std::int64_t deadline = timeout_ms < 0 ? kNever : clock_ns_locked() + timeout_ms * kMs;
  for (;;) {
    advance_locked(clock_ns_locked());
    int ready = 0;
    for (nfds_t i = 0; i < n; ++i) {
      if (files_.count(fds[i].fd) != 0) {
        fds[i].revents = static_cast<short>(events_locked(fds[i].fd) & (fds[i].events | POLLERR | POLLHUP | POLLNVAL));
      } else if (real::poll(&fds[i], 1, 0) < 0) {
        return -1;
      }
      if (fds[i].revents != 0) ++ready;
    }
    if (ready > 0 || timeout_ms == 0 || clock_ns_locked() >= deadline) return ready;
    wait_locked(lock, std::min(deadline, next_event_ns_locked()));
  }
}

void Device::cue(const Cue& c) {
  std::lock_guard lock(mu_);
  cues_.push_back(c);
}

void Device::set_present(bool present) {
  std::lock_guard lock(mu_);
  set_present_locked(present);
}

std::int64_t Device::now_ns() const {
  std::lock_guard lock(mu_);
  return clock_ns_locked();
}

void Device::advance_ns(std::int64_t ns) {
  std::lock_guard lock(mu_);
  if (cfg_.virtual_clock) virtual_now_ns_ += ns;
  advance_locked(clock_ns_locked());
}

Stats Device::stats() const {
  std::lock_guard lock(mu_);
  Stats s = stats_;
  s.open_fds = static_cast<int>(files_.size());
  s.live_mappings = static_cast<int>(mappings_.size());
  s.buffers = static_cast<std::uint32_t>(buffers_.size());
  s.streaming = streaming_;
  return s;
}

Mode Device::current_mode() const {
  std::lock_guard lock(mu_);
  Mode m = cfg_.modes[mode_index_];
  m.intervals = {interval_};
  return m;
}

std::uint32_t Device::bytes_per_line() const {
  std::lock_guard lock(mu_);
  return bytes_per_line_;
}

namespace {
std::size_t grey_frame(const FrameRequest& r, std::span<std::uint8_t> out) {
  if (r.fourcc != V4L2_PIX_FMT_YUYV) return 0;  // MJPG needs a frames callback
  const std::size_t n = std::min(out.size(), static_cast<std::size_t>(r.bytes_per_line) * r.height_px);
  for (std::size_t i = 0; i < n; ++i) out[i] = (i % 2 == 0) ? 126 : 128;
  return n;
}
}  // namespace

}  // namespace cdpr::test::fake_uvc
