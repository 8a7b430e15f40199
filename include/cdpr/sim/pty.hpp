// A pseudo-terminal pair for the simulated board: the simulator reads and writes the master,
// the host opens the slave path (/dev/pts/N) like any serial device. Raw mode, no echo.
// Closing the master is what unplugging a USB board looks like to the host (reads give EIO).
// One owner thread.
#pragma once

#include <string>

#include "cdpr/core/result.hpp"

namespace cdpr::sim {

class Pty {
 public:
  Pty() = default;
  ~Pty();
  Pty(Pty&& o) noexcept;
  Pty& operator=(Pty&& o) noexcept;
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;

  /// Opens a raw pty pair; the master is non-blocking.
  static Result<Pty> open();

  int master_fd() const { return master_; }
  const std::string& slave_path() const { return slave_path_; }
  /// Closes the master (the host sees the device vanish) and the simulator's own slave handle.
  void close();

 private:
  int master_ = -1;
  int slave_ = -1;  ///< kept open so the master never reads EIO between host sessions
  std::string slave_path_;
};

}  // namespace cdpr::sim
