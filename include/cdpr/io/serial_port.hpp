// A serial port on POSIX termios: raw 8N1, no flow control, reads and writes with timeouts.
// Works the same on a USB CDC device (/dev/ttyACM0), a UART and a pseudo-terminal (the
// simulated board). Not thread-safe: one thread (the link thread) owns a port.
// A vanished device (unplugged, pty master closed) is reported as an error, never a hang.
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include "cdpr/core/result.hpp"

namespace cdpr::io {

class SerialPort {
 public:
  SerialPort() = default;
  ~SerialPort();
  SerialPort(SerialPort&& other) noexcept;
  SerialPort& operator=(SerialPort&& other) noexcept;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Opens `device` in raw mode at `baud` (one of the standard rates 9600..2000000).
  static Result<SerialPort> open(const std::string& device, int baud);

  bool is_open() const { return fd_ >= 0; }
  const std::string& device() const { return device_; }

  /// Reads what is available, waiting up to timeout_s for the first byte (0 = do not wait).
  /// Returns the number of bytes read (0 on timeout); an error when the device is gone.
  Result<std::size_t> read_some(std::span<char> buf, double timeout_s);
  /// Writes all bytes, waiting up to timeout_s in total for the device to take them.
  Result<void> write_all(std::span<const char> bytes, double timeout_s);
  Result<void> write_all(const std::string& s, double timeout_s) {
    return write_all(std::span<const char>(s.data(), s.size()), timeout_s);
  }
  /// Discards bytes received but not yet read.
  void flush_input();
  void close();

 private:
  int fd_ = -1;
  std::string device_;
};

}  // namespace cdpr::io
