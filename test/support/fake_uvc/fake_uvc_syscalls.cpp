// The interposed system-call wrappers. They are defined in the test executable, so its own
// code and the static libraries linked into it (cdpr_io) call these instead of libc's; each
// one hands the emulated device's path and descriptors to the Device and forwards the rest to
// libc through fake_uvc_real.hpp. Signatures (and __THROW) match glibc's declarations.
// Threads: any.
#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstring>
#include <mutex>
#include <vector>

#include "fake_uvc_device.hpp"
#include "fake_uvc_real.hpp"

namespace cdpr::test::fake_uvc {

namespace {
std::mutex g_install_mu;
std::shared_ptr<Device> g_device;

template <class F>
F resolve(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

std::shared_ptr<Device> device_for_fd(int fd) {
  auto d = installed_device();
  return d && d->is_fd(fd) ? d : nullptr;
}

std::shared_ptr<Device> device_for_path(const char* path) {
  auto d = installed_device();
  return d && path != nullptr && d->is_path(path) ? d : nullptr;
}

std::shared_ptr<Device> device_for_pollfds(const pollfd* fds, nfds_t n) {
  auto d = installed_device();
  if (!d) return nullptr;
  for (nfds_t i = 0; i < n; ++i) {
    if (d->is_fd(fds[i].fd)) return d;
  }
  return nullptr;
}
}  // namespace

std::shared_ptr<Device> installed_device() {
  std::lock_guard lock(g_install_mu);
  return g_device;
}

void install_device(std::shared_ptr<Device> d) {
  std::lock_guard lock(g_install_mu);
  g_device = std::move(d);
}

namespace real {
// Function-local statics: resolved on first use, thread-safe, and before main if need be.
int open(const char* path, int flags, mode_t mode) {
  static auto f = resolve<int (*)(const char*, int, ...)>("open");
  return f(path, flags, mode);
}
int openat(int dirfd, const char* path, int flags, mode_t mode) {
  static auto f = resolve<int (*)(int, const char*, int, ...)>("openat");
  return f(dirfd, path, flags, mode);
}
int close(int fd) {
  static auto f = resolve<int (*)(int)>("close");
  return f(fd);
}
int ioctl(int fd, unsigned long request, void* arg) {
  static auto f = resolve<int (*)(int, unsigned long, ...)>("ioctl");
  return f(fd, request, arg);
}
void* mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) {
  static auto f = resolve<void* (*)(void*, std::size_t, int, int, int, off_t)>("mmap");
  return f(addr, length, prot, flags, fd, offset);
}
int munmap(void* addr, std::size_t length) {
  static auto f = resolve<int (*)(void*, std::size_t)>("munmap");
  return f(addr, length);
}
int poll(pollfd* fds, nfds_t n, int timeout_ms) {
  static auto f = resolve<int (*)(pollfd*, nfds_t, int)>("poll");
  return f(fds, n, timeout_ms);
}
int select(int n, fd_set* r, fd_set* w, fd_set* e, timeval* timeout) {
  static auto f = resolve<int (*)(int, fd_set*, fd_set*, fd_set*, timeval*)>("select");
  return f(n, r, w, e, timeout);
}
ssize_t read(int fd, void* buf, std::size_t count) {
  static auto f = resolve<ssize_t (*)(int, void*, std::size_t)>("read");
  return f(fd, buf, count);
}
int stat(const char* path, struct stat* st) {
  static auto f = resolve<int (*)(const char*, struct stat*)>("stat");
  return f(path, st);
}
}  // namespace real

namespace {
int open_common(const char* path, int flags, mode_t mode, int dirfd, bool at) {
  if (auto d = device_for_path(path)) return d->open_fd(flags);
  return at ? real::openat(dirfd, path, flags, mode) : real::open(path, flags, mode);
}

mode_t mode_arg(int flags, va_list ap) {
  // The mode argument exists only with O_CREAT / O_TMPFILE (open(2)).
  if ((flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE) return static_cast<mode_t>(va_arg(ap, int));
  return 0;
}

int stat_device(const char* path, struct stat* st) {
  auto d = device_for_path(path);
  if (!d) return real::stat(path, st);
  if (!d->present()) {
    errno = ENOENT;
    return -1;
  }
  std::memset(st, 0, sizeof *st);
  st->st_mode = S_IFCHR | 0660;
  st->st_rdev = makedev(81, 0);  // the video4linux major
  return 0;
}

int select_device(Device& d, int n, fd_set* r, fd_set* w, fd_set* e, timeval* timeout) {
  std::vector<pollfd> fds;
  for (int fd = 0; fd < n; ++fd) {
    int ev = 0;
    if (r && FD_ISSET(fd, r)) ev |= POLLIN;
    if (w && FD_ISSET(fd, w)) ev |= POLLOUT;
    if (e && FD_ISSET(fd, e)) ev |= POLLPRI;
    if (ev) fds.push_back({fd, static_cast<short>(ev), 0});
  }
  const int ms = timeout ? static_cast<int>(timeout->tv_sec * 1000 + timeout->tv_usec / 1000) : -1;
  const int got = d.poll(fds.data(), fds.size(), ms);
  if (got < 0) return got;
  if (r) FD_ZERO(r);
  if (w) FD_ZERO(w);
  if (e) FD_ZERO(e);
  int count = 0;
  for (const pollfd& p : fds) {
    // select reports an error condition as readable (the read then fails), as the kernel does.
    if (r && (p.revents & (POLLIN | POLLERR | POLLHUP))) {
      FD_SET(p.fd, r);
      ++count;
    }
    if (w && (p.revents & POLLOUT)) {
      FD_SET(p.fd, w);
      ++count;
    }
    if (e && (p.revents & POLLPRI)) {
      FD_SET(p.fd, e);
      ++count;
    }
  }
  return count;
}
}  // namespace

}  // namespace cdpr::test::fake_uvc

using namespace cdpr::test::fake_uvc;

extern "C" {

int open(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, AT_FDCWD, false);
}

int open64(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, AT_FDCWD, false);
}

int openat(int dirfd, const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = mode_arg(flags, ap);
  va_end(ap);
  return open_common(path, flags, mode, dirfd, true);
}

int close(int fd) {
  if (auto d = device_for_fd(fd)) return d->close_fd(fd);
  return real::close(fd);
}

int ioctl(int fd, unsigned long request, ...) __THROW {
  va_list ap;
  va_start(ap, request);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  if (auto d = device_for_fd(fd)) return d->ioctl(fd, request, arg);
  return real::ioctl(fd, request, arg);
}

void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) __THROW {
  if (auto d = device_for_fd(fd)) return d->mmap(fd, length, offset);
  return real::mmap(addr, length, prot, flags, fd, offset);
}

void* mmap64(void* addr, size_t length, int prot, int flags, int fd, off64_t offset) __THROW {
  return mmap(addr, length, prot, flags, fd, static_cast<off_t>(offset));
}

int munmap(void* addr, size_t length) __THROW {
  int result = 0;
  if (auto d = installed_device(); d && d->munmap(addr, &result)) return result;
  return real::munmap(addr, length);
}

int poll(struct pollfd* fds, nfds_t n, int timeout_ms) {
  if (auto d = device_for_pollfds(fds, n)) return d->poll(fds, n, timeout_ms);
  return real::poll(fds, n, timeout_ms);
}

int select(int n, fd_set* r, fd_set* w, fd_set* e, struct timeval* timeout) {
  auto d = installed_device();
  bool ours = false;
  for (int fd = 0; d && fd < n && !ours; ++fd) {
    ours = d->is_fd(fd) && ((r && FD_ISSET(fd, r)) || (w && FD_ISSET(fd, w)) || (e && FD_ISSET(fd, e)));
  }
  if (ours) return select_device(*d, n, r, w, e, timeout);
  return real::select(n, r, w, e, timeout);
}

ssize_t read(int fd, void* buf, size_t count) {
  if (device_for_fd(fd)) {
    errno = EINVAL;  // uvcvideo has no read() I/O (no V4L2_CAP_READWRITE)
    return -1;
  }
  return real::read(fd, buf, count);
}

int stat(const char* __restrict path, struct stat* __restrict st) __THROW { return stat_device(path, st); }

int stat64(const char* __restrict path, struct stat64* __restrict st) __THROW {
  static_assert(sizeof(struct stat64) == sizeof(struct stat), "LP64: stat and stat64 are one layout");
  return stat_device(path, reinterpret_cast<struct stat*>(st));
}

}  // extern "C"
