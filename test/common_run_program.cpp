#include "run_program.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace cdpr::test {

RunResult run(const std::string& command) {
  static int counter = 0;
  const std::string base = testing::TempDir() + "/cdpr_run_" + std::to_string(::getpid()) + "_" +
                           std::to_string(counter++);
  const std::string full = command + " >" + base + ".out 2>" + base + ".err </dev/null";
  RunResult r;
  const int status = std::system(full.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

}  // namespace cdpr::test
