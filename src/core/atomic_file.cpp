#include "cdpr/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace cdpr {

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

namespace {
std::string errno_text() { return std::strerror(errno); }
}  // namespace

Result<void> write_file_atomically(const std::string& path, const std::string& contents) {
  if (path.empty()) return fail("no output path");
  std::string tmpl = path + ".tmp-XXXXXX";
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) return fail(path + ": cannot create a temporary file: " + errno_text());
  auto abandon = [&](const std::string& what) {
    const std::string reason = path + ": " + what + ": " + errno_text();
    ::close(fd);
    ::unlink(tmpl.c_str());
    return fail(reason);
  };
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return abandon("write failed");
    done += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) return abandon("chmod failed");
  if (::fsync(fd) != 0) return abandon("fsync failed");
  if (::close(fd) != 0) {
    ::unlink(tmpl.c_str());
    return fail(path + ": close failed: " + errno_text());
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const std::string reason = path + ": rename failed: " + errno_text();
    ::unlink(tmpl.c_str());
    return fail(reason);
  }
  // The rename is durable only once the folder's entry is on disk.
  const int dir = ::open(directory_of(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return {};
}

}  // namespace cdpr
