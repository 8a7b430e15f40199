// A stand-in for systemd's notify socket: a unix datagram socket bound in a temp dir, with
// NOTIFY_SOCKET pointing at it; the test reads the datagrams the notifier sends.
#include "cdpr/runtime/systemd_notify.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace cdpr::runtime {
namespace {

class FakeNotifySocket {
 public:
  FakeNotifySocket() {
    path_ = (dir_ / "notify").string();
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path_.c_str());
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ADD_FAILURE() << "bind " << path_;
    ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
  }
  ~FakeNotifySocket() {
    ::unsetenv("NOTIFY_SOCKET");
    ::close(fd_);
  }
  /// The next datagram, or "" if none arrives within a second (a bound, not a timing check).
  std::string next() {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 1000) != 1) return "";
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
  }

 private:
  const cdpr::test::TempDir dir_{"cdpr-notify-"};
  std::string path_;
  int fd_ = -1;
};

TEST(SystemdNotify, SendsReadyWatchdogStatusStopping) {
  FakeNotifySocket sock;
  SystemdNotifier n;
  auto r = n.ready();
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(*r);
  EXPECT_EQ(sock.next(), "READY=1");
  ASSERT_TRUE(n.watchdog());
  EXPECT_EQ(sock.next(), "WATCHDOG=1");
  ASSERT_TRUE(n.status("homing: iteration 2, error 0.31 mm\nsecond line"));
  EXPECT_EQ(sock.next(), "STATUS=homing: iteration 2, error 0.31 mm second line");
  ASSERT_TRUE(n.stopping());
  EXPECT_EQ(sock.next(), "STOPPING=1");
}

TEST(SystemdNotify, NoSocketIsANoOp) {
  ::unsetenv("NOTIFY_SOCKET");
  SystemdNotifier n;
  auto r = n.ready();
  ASSERT_TRUE(r);
  EXPECT_FALSE(*r);
}

TEST(SystemdNotify, SocketGoneIsAnError) {
  ::setenv("NOTIFY_SOCKET", "/tmp/cdpr-no-such-dir/notify", 1);
  SystemdNotifier n;
  auto r = n.watchdog();
  ::unsetenv("NOTIFY_SOCKET");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("sd_notify(WATCHDOG) failed"), std::string::npos);
}

TEST(SystemdNotify, WatchdogIntervalFromEnvironment) {
  ::setenv("WATCHDOG_USEC", "3000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  {
    SystemdNotifier n;
    EXPECT_DOUBLE_EQ(n.watchdog_interval_s(), 3.0);
    EXPECT_DOUBLE_EQ(n.watchdog_feed_period_s(), 1.5);
  }
  ::setenv("WATCHDOG_PID", "1", 1);  // meant for another process
  {
    SystemdNotifier n;
    EXPECT_DOUBLE_EQ(n.watchdog_interval_s(), 0.0);
  }
  ::unsetenv("WATCHDOG_USEC");
  ::unsetenv("WATCHDOG_PID");
  SystemdNotifier off;
  EXPECT_DOUBLE_EQ(off.watchdog_interval_s(), 0.0);
  EXPECT_DOUBLE_EQ(off.watchdog_feed_period_s(), 0.0);
}

}  // namespace
}  // namespace cdpr::runtime
