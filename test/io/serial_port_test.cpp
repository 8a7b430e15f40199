// The termios serial port on a real pseudo-terminal: raw bytes both ways, read timeouts,
// clear errors for bad devices and baud rates, and a vanished device (pty master closed).
#include <gtest/gtest.h>

#include <array>
#include <fstream>
#include <string>

#include <unistd.h>

#include "cdpr/io/serial_port.hpp"
#include "cdpr/sim/pty.hpp"

namespace cdpr {
namespace {

std::string read_all(int fd) {
  std::string s;
  std::array<char, 256> b;
  for (int i = 0; i < 50; ++i) {
    const ssize_t n = ::read(fd, b.data(), b.size());
    if (n > 0) s.append(b.data(), static_cast<std::size_t>(n));
    if (n <= 0 && !s.empty()) break;
    usleep(2000);
  }
  return s;
}

TEST(SerialPort, BytesGoBothWaysUnchanged) {
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty);
  auto port = io::SerialPort::open(pty->slave_path(), 115200);
  ASSERT_TRUE(port) << port.error().message;
  // Raw mode: CR, LF, 0x18 and high bytes pass untranslated, nothing is echoed.
  const std::string out = "G1X1\r\n\x18?\x85";
  ASSERT_TRUE(port->write_all(out, 1.0));
  EXPECT_EQ(read_all(pty->master_fd()), out);
  const std::string in = "ok\r\n<Idle>\n";
  ASSERT_EQ(::write(pty->master_fd(), in.data(), in.size()), static_cast<ssize_t>(in.size()));
  std::array<char, 64> buf{};
  std::string got;
  for (int i = 0; i < 20 && got.size() < in.size(); ++i) {
    auto n = port->read_some(buf, 0.1);
    ASSERT_TRUE(n);
    got.append(buf.data(), *n);
  }
  EXPECT_EQ(got, in);
}

TEST(SerialPort, ReadTimesOutWithZeroBytes) {
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty);
  auto port = io::SerialPort::open(pty->slave_path(), 115200);
  ASSERT_TRUE(port);
  std::array<char, 16> buf{};
  auto n = port->read_some(buf, 0.02);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 0u);
}

TEST(SerialPort, ClosedMasterIsADisconnect) {
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty);
  auto port = io::SerialPort::open(pty->slave_path(), 115200);
  ASSERT_TRUE(port);
  pty->close();
  std::array<char, 16> buf{};
  auto n = port->read_some(buf, 0.5);
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("disconnected"), std::string::npos) << n.error().message;
}

TEST(SerialPort, BadDeviceAndBaudAreClearErrors) {
  auto missing = io::SerialPort::open("/dev/no-such-tty", 115200);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("cannot open"), std::string::npos);
  auto notty = io::SerialPort::open("/dev/null", 115200);
  ASSERT_FALSE(notty);
  EXPECT_NE(notty.error().message.find("not a serial port"), std::string::npos);
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty);
  auto baud = io::SerialPort::open(pty->slave_path(), 12345);
  ASSERT_FALSE(baud);
  EXPECT_NE(baud.error().message.find("baud"), std::string::npos);
  io::SerialPort closed;
  std::array<char, 4> buf{};
  EXPECT_FALSE(closed.read_some(buf, 0));
  EXPECT_FALSE(closed.write_all(std::string("x"), 0.1));
}

TEST(SerialPort, APortInUseIsRefusedNamingTheProcessThatHoldsIt) {
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty);
  {
    auto first = io::SerialPort::open(pty->slave_path(), 115200);
    ASSERT_TRUE(first) << first.error().message;
    // Another open (here: of this same process, as a second program would) is refused before
    // it can write a byte, and the message says whom to stop.
    auto second = io::SerialPort::open(pty->slave_path(), 115200);
    ASSERT_FALSE(second);
    std::string comm;
    std::ifstream("/proc/self/comm") >> comm;
    EXPECT_EQ(second.error().message, pty->slave_path() + ": in use by pid " + std::to_string(getpid()) + " (" + comm +
                                          ") (the port is locked; stop that program first)");
  }
  // Closed: the lock went with it.
  EXPECT_TRUE(io::SerialPort::open(pty->slave_path(), 115200));
}

}  // namespace
}  // namespace cdpr
