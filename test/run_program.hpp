// Runs a built program the way a user would and captures what it prints (CLI contract tests).
#pragma once

#include <cstdlib>
#include <string>

namespace cdpr::test {

/// Factor on the tests' waiting budgets (never on what they assert): CDPR_TEST_TIME_SCALE, default
/// 1. scripts/sanitize sets it, since code under ASan or TSan runs several times slower.
inline double test_time_scale() {
  const char* v = std::getenv("CDPR_TEST_TIME_SCALE");
  const double f = v != nullptr ? std::atof(v) : 1.0;
  return f >= 1.0 ? f : 1.0;
}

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
