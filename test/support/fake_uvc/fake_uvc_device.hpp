// The emulated camera's state (internal to fake_uvc): modes, buffers, stream, controls, faults,
// clock. Every public method takes the mutex; the *_locked helpers expect it held.
// Threads: any.
#pragma once

#include <linux/videodev2.h>
#include <poll.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "fake_uvc.hpp"

namespace cdpr::test::fake_uvc {

/// Driver-side buffer memory; freed when neither the device nor a mapping holds it (as the
/// kernel keeps buffers alive while mapped).
struct BufferMemory {
  explicit BufferMemory(std::size_t length);
  ~BufferMemory();
  std::uint8_t* data;
  std::size_t length;
};

struct Buffer {
  enum class State { dequeued, queued, done };
  std::shared_ptr<BufferMemory> memory;
  State state = State::dequeued;
  std::uint32_t bytes_used = 0, flags = 0;
  std::uint64_t sequence = 0;
  std::int64_t timestamp_ns = 0;
};

struct Control {
  v4l2_queryctrl info;
  std::int32_t value;
};

class Device {
 public:
  explicit Device(Config config);
  ~Device();

  bool is_path(const char* path) const;
  bool is_fd(int fd) const;
  int open_fd(int flags);
  int close_fd(int fd);
  int ioctl(int fd, unsigned long request, void* arg);
  void* mmap(int fd, std::size_t length, off_t offset);
  /// True if `addr` is one of this device's mappings (then *result is munmap's result).
  bool munmap(void* addr, int* result);
  /// poll() over fds of which at least one is this device's.
  int poll(pollfd* fds, nfds_t n, int timeout_ms);
  bool present() const;

  // FakeUvc's interface
  void cue(const Cue& c);
  void set_present(bool present);
  std::int64_t now_ns() const;
  void advance_ns(std::int64_t ns);
  Stats stats() const;
  std::int32_t control(std::uint32_t id) const;
  Mode current_mode() const;
  std::uint32_t bytes_per_line() const;

 private:
  struct OpenFile {
    std::uint64_t generation;  // device instance it was opened on (a replug makes a new one)
    bool nonblocking;
  };
  // fake_uvc_ioctl.cpp
  int format_ioctl_locked(unsigned long request, void* arg);
  int buffer_ioctl_locked(int fd, unsigned long request, void* arg);
  int g_fmt_locked(v4l2_format* f) const;
  int s_fmt_locked(v4l2_format* f, bool try_only);
  int parm_locked(v4l2_streamparm* p, bool set);
  int reqbufs_locked(int fd, v4l2_requestbuffers* r);
  int dqbuf_locked(std::unique_lock<std::mutex>& lock, const OpenFile& f, v4l2_buffer* b);
  void fill_buffer_locked(std::uint32_t index, v4l2_buffer* b) const;
  int streamon_locked(int fd);
  void streamoff_locked();
  // fake_uvc_controls.cpp
  void init_controls();
  int control_ioctl_locked(unsigned long request, void* arg);
  Control* find_control_locked(std::uint32_t id);
  int set_control_locked(std::uint32_t id, std::int32_t value);
  int ext_controls_locked(v4l2_ext_controls* c, unsigned long request);
  // fake_uvc_device.cpp
  void advance_locked(std::int64_t now_ns);
  void produce_locked(std::int64_t due_ns);
  void apply_cue_locked(const Cue& c, std::int64_t due_ns, std::uint32_t* frame_flags, int* cut, int* garbage);
  std::int64_t next_event_ns_locked() const;
  short events_locked(int fd);
  std::int64_t clock_ns_locked() const;
  void wait_locked(std::unique_lock<std::mutex>& lock, std::int64_t until_ns);
  void set_present_locked(bool present);
  std::uint32_t sizeimage_locked() const;
  std::int64_t interval_ns_locked() const;

  Config cfg_;
  mutable std::mutex mu_;
  // files_ is written with both mutexes held and read with either: is_fd() (asked by every
  // close/read/ioctl in the process) takes only fds_mu_, so a frames callback running under
  // mu_ may still do file I/O of its own.
  mutable std::mutex fds_mu_;
  std::condition_variable changed_;
  std::map<int, OpenFile> files_;
  std::uint64_t generation_ = 1;
  bool present_ = true;
  std::int64_t replug_at_ns_ = 0;  // 0 = only replug()
  std::int64_t virtual_now_ns_ = 1'000'000'000'000;  // 1000 s: far from 0 like a real uptime

  std::size_t mode_index_ = 0;
  Interval interval_{};
  std::uint32_t bytes_per_line_ = 0;

  int owner_fd_ = -1;  // the descriptor that allocated the buffers
  std::vector<Buffer> buffers_;
  std::deque<std::uint32_t> queued_, done_;
  std::map<void*, std::shared_ptr<BufferMemory>> mappings_;
  bool streaming_ = false;
  std::int64_t next_due_ns_ = 0;
  std::uint64_t next_sequence_ = 0;
  int rate_divisor_ = 1;
  std::int64_t stall_until_ns_ = 0;
  bool pending_eio_ = false;
  std::vector<Cue> cues_;

  std::vector<Control> controls_;
  std::vector<std::uint8_t> scratch_;  // a frame's payload before quirks
  Stats stats_;
};

/// The installed device (nullptr when no FakeUvc exists).
std::shared_ptr<Device> installed_device();
void install_device(std::shared_ptr<Device> d);

}  // namespace cdpr::test::fake_uvc
