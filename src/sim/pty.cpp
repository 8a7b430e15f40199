#include "cdpr/sim/pty.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

namespace cdpr::sim {

Pty::~Pty() { close(); }

Pty::Pty(Pty&& o) noexcept : master_(o.master_), slave_(o.slave_), slave_path_(std::move(o.slave_path_)) {
  o.master_ = o.slave_ = -1;
}

Pty& Pty::operator=(Pty&& o) noexcept {
  if (this != &o) {
    close();
    master_ = o.master_;
    slave_ = o.slave_;
    slave_path_ = std::move(o.slave_path_);
    o.master_ = o.slave_ = -1;
  }
  return *this;
}

Result<Pty> Pty::open() {
  int m = -1;
  int s = -1;
  char name[256] = {};
  termios tio{};
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  if (openpty(&m, &s, name, &tio, nullptr) != 0) return fail(std::string("openpty failed: ") + std::strerror(errno));
  const int flags = fcntl(m, F_GETFL);
  fcntl(m, F_SETFL, flags | O_NONBLOCK);
  fcntl(m, F_SETFD, FD_CLOEXEC);
  fcntl(s, F_SETFD, FD_CLOEXEC);
  Pty p;
  p.master_ = m;
  p.slave_ = s;
  p.slave_path_ = name;
  return p;
}

void Pty::close() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
  master_ = slave_ = -1;
}

}  // namespace cdpr::sim
