// file_lock.hpp. /proc/locks lines read "1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF": the
// pid, then the file's device (major:minor, hex) and inode.
#include "cdpr/io/file_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace cdpr::io {

bool try_lock_exclusive(int fd) {
  int r;
  do {
    r = ::flock(fd, LOCK_EX | LOCK_NB);
  } while (r != 0 && errno == EINTR);
  return r == 0;
}

std::string lock_holder(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return "another process";
  char want[64];
  std::snprintf(want, sizeof want, "%02x:%02x:%llu", major(st.st_dev), minor(st.st_dev),
                static_cast<unsigned long long>(st.st_ino));
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    std::istringstream in(line);
    std::string index, kind, mode, access, pid, file;
    if (line.find("->") != std::string::npos) continue;  // a waiter, not the holder
    in >> index >> kind >> mode >> access >> pid >> file;
    if (kind != "FLOCK" || file != want) continue;
    std::ifstream comm("/proc/" + pid + "/comm");
    std::string name;
    std::getline(comm, name);
    return "pid " + pid + (name.empty() ? "" : " (" + name + ")");
  }
  return "another process";
}

Result<FileLock> FileLock::acquire(const std::string& path, const std::string& contents) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return fail(path + ": cannot create the lock file: " + std::strerror(errno));
  FileLock lock(fd);
  if (!try_lock_exclusive(fd)) {
    if (errno != EWOULDBLOCK) return fail(path + ": cannot lock: " + std::strerror(errno));
    return fail(path + ": held by " + lock_holder(path));
  }
  // Who holds it, for a person reading the file; the lock itself is what counts.
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, contents.data(), contents.size(), 0) != static_cast<ssize_t>(contents.size())) {
    return fail(path + ": cannot write the lock file: " + std::strerror(errno));
  }
  return lock;
}

FileLock& FileLock::operator=(FileLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace cdpr::io
