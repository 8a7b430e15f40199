// The simulator's long closed-loop runs (home, calibrate in the loop, circles and squares) each
// render 1080p frames at 15 fps besides the daemon's own work. Two at once on a 2-core machine
// starve each other's simulated board and camera (ctest -j2 starts them together), and a run then
// measures the simulator falling behind rather than the daemon. They take turns: this holds an
// exclusive lock shared by every test process on the machine while one runs. Tests only.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace cdpr::test {

class ClosedLoopTurn {
 public:
  ClosedLoopTurn() : fd_(::open("/tmp/cdpr-closed-loop-tests.lock", O_RDWR | O_CREAT | O_CLOEXEC, 0666)) {
    if (fd_ >= 0) {
      while (::flock(fd_, LOCK_EX) != 0) {
      }
    }
  }
  ~ClosedLoopTurn() {
    if (fd_ >= 0) ::close(fd_);
  }
  ClosedLoopTurn(const ClosedLoopTurn&) = delete;
  ClosedLoopTurn& operator=(const ClosedLoopTurn&) = delete;

 private:
  int fd_;
};

}  // namespace cdpr::test
