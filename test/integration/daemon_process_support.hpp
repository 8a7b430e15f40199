// Runs cdpr-servod (or any program) as a child process for the integration tests: started with
// extra environment, stderr captured to a file, stopped with a signal, exit status collected
// with a timeout (a hung daemon fails the test instead of hanging it).
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace cdpr::test {

class ChildProcess {
 public:
  /// Starts argv[0] with argv; `env` entries ("NAME=value") are added to the environment.
  /// stdout and stderr go to `log_path`.
  ChildProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env, const std::string& log_path);
  ~ChildProcess();  ///< SIGKILL if still running
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  void signal(int sig);
  /// The exit status (or 128 + signal) once it ended, nullopt if still running after timeout_s.
  std::optional<int> wait(double timeout_s);
  std::string log() const;

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string log_path_;
};

/// Path of the built daemon.
inline std::string servod_exe() { return std::string(CDPR_BINARY_DIR) + "/apps/cdpr-servod/cdpr-servod"; }

/// An LCM URL on the loopback, unique to this process (tests run in parallel).
std::string test_lcm_url();

}  // namespace cdpr::test
