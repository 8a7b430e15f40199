// Small pieces every V4L2 file in io/ uses: ioctl retried on EINTR, a fourcc as text.
// Internal to cdpr_io (not installed).
#pragma once

#include <sys/ioctl.h>

#include <cerrno>
#include <cstdint>
#include <string>

namespace cdpr::io::detail {

inline int xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r == -1 && errno == EINTR);
  return r;
}

/// "MJPG", "YUYV": the four characters of a V4L2 pixel format code.
inline std::string fourcc_text(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
  return s;
}

}  // namespace cdpr::io::detail
