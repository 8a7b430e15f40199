// Runs a built program the way a user would and captures what it prints (CLI contract tests).
#pragma once

#include <string>

namespace cdpr::test {

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// Runs `command` through /bin/sh; stdout and stderr captured separately.
RunResult run(const std::string& command);

/// Path of the built `cdpr` program.
inline std::string cdpr_exe() { return std::string(CDPR_BINARY_DIR) + "/apps/cdpr"; }

}  // namespace cdpr::test
