// One owner per resource: exclusive advisory locks (flock) on a file or a serial port, the
// way serial tools (picocom, the tty tools of util-linux) take a port, and the holder of a lock
// named from /proc/locks, so a refusal says which process to stop.
// Threads: start-up code, any thread.
#pragma once

#include <string>

#include "cdpr/core/result.hpp"

namespace cdpr::io {

/// An exclusive flock on a lock file, held until destroyed (or the process ends: the kernel
/// drops it then, so a crash never leaves a stale lock).
class FileLock {
 public:
  /// Creates `path` if needed, locks it without waiting and writes `contents` into it (who holds
  /// it, for a person reading the file). Fails, naming the holder, when another process holds it.
  static Result<FileLock> acquire(const std::string& path, const std::string& contents);
  FileLock(FileLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&& o) noexcept;
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  ~FileLock();

 private:
  explicit FileLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

/// Takes an exclusive flock on an open descriptor without waiting; false if another open file
/// holds one (the caller names the holder with lock_holder()).
bool try_lock_exclusive(int fd);

/// "pid 1234 (cdpr-servod)" for the process holding a flock on `path` (from /proc/locks and
/// /proc/PID/comm), "another process" when it cannot be told.
std::string lock_holder(const std::string& path);

}  // namespace cdpr::io
