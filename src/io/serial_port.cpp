#include "cdpr/io/serial_port.hpp"
#include "cdpr/io/file_lock.hpp"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

namespace cdpr::io {

namespace {

Result<speed_t> baud_constant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    default: return fail("unsupported baud rate " + std::to_string(baud));
  }
}

int timeout_ms(double timeout_s) {
  if (!(timeout_s > 0)) return 0;
  return static_cast<int>(std::ceil(std::min(timeout_s, 3600.0) * 1000.0));
}

std::string errno_text() { return std::strerror(errno); }

}  // namespace

SerialPort::~SerialPort() { close(); }

SerialPort::SerialPort(SerialPort&& other) noexcept : fd_(other.fd_), device_(std::move(other.device_)) {
  other.fd_ = -1;
}

SerialPort& SerialPort::operator=(SerialPort&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = other.fd_;
    device_ = std::move(other.device_);
    other.fd_ = -1;
  }
  return *this;
}

Result<SerialPort> SerialPort::open(const std::string& device, int baud) {
  auto speed = baud_constant(baud);
  if (!speed) return std::unexpected(speed.error());
  // O_NONBLOCK so open() never waits for carrier; reads and writes wait in poll() instead.
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(device + ": cannot open: " + errno_text());
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    return fail(device + ": not a serial port: " + why);
  }
  // One owner per port, locked the way serial tools lock it: a second program (another daemon,
  // `cdpr board`, a terminal) is refused before it can write a byte to the board.
  if (!io::try_lock_exclusive(fd)) {
    ::close(fd);
    return fail(device + ": in use by " + io::lock_holder(device) + " (the port is locked; stop that program first)");
  }
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  cfsetispeed(&tio, *speed);
  cfsetospeed(&tio, *speed);
  if (tcsetattr(fd, TCSANOW, &tio) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    return fail(device + ": cannot configure: " + why);
  }
  SerialPort p;
  p.fd_ = fd;
  p.device_ = device;
  return p;
}

Result<std::size_t> SerialPort::read_some(std::span<char> buf, double timeout_s) {
  if (fd_ < 0) return fail("serial port is closed");
  pollfd pfd{fd_, POLLIN, 0};
  int n = 0;
  do {
    n = ::poll(&pfd, 1, timeout_ms(timeout_s));
  } while (n < 0 && errno == EINTR);
  if (n < 0) return fail(device_ + ": poll failed: " + errno_text());
  if (n == 0) return std::size_t{0};
  if ((pfd.revents & POLLIN) == 0 && (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
    return fail(device_ + ": device disconnected");
  }
  const ssize_t r = ::read(fd_, buf.data(), buf.size());
  if (r > 0) return static_cast<std::size_t>(r);
  if (r == 0) return fail(device_ + ": device disconnected");
  if (errno == EAGAIN || errno == EINTR) return std::size_t{0};
  // EIO is what a pty slave reads once its master is closed, and a USB device once unplugged.
  return fail(device_ + ": device disconnected (" + errno_text() + ")");
}

Result<void> SerialPort::write_all(std::span<const char> bytes, double timeout_s) {
  if (fd_ < 0) return fail("serial port is closed");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno != EAGAIN && errno != EINTR) {
      return fail(device_ + ": write failed, device disconnected? (" + errno_text() + ")");
    }
    const double left_s =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left_s <= 0) return fail(device_ + ": write timed out");
    pollfd pfd{fd_, POLLOUT, 0};
    const int n = ::poll(&pfd, 1, timeout_ms(left_s));
    if (n > 0 && (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      return fail(device_ + ": device disconnected");
    }
  }
  return {};
}

void SerialPort::flush_input() {
  if (fd_ >= 0) tcflush(fd_, TCIFLUSH);
}

void SerialPort::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

}  // namespace cdpr::io
