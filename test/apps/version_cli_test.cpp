// Every program prints `NAME VERSION` with --version (the version of the top CMakeLists.txt) and
// exits 0, so an installed copy says what it is.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

std::string project_version() {
  std::ifstream in(std::string(CDPR_SOURCE_DIR) + "/CMakeLists.txt");
  std::stringstream ss;
  ss << in.rdbuf();
  std::smatch m;
  const std::string text = ss.str();
  return std::regex_search(text, m, std::regex(R"(project\(cdpr_servo VERSION ([0-9.]+))")) ? m[1].str() : "";
}

TEST(VersionCli, EveryProgramPrintsItsVersion) {
  const std::string version = project_version();
  ASSERT_FALSE(version.empty());
  const std::string servod = std::string(CDPR_BINARY_DIR) + "/apps/cdpr-servod/cdpr-servod";
  for (const auto& [exe, name] : {std::pair{cdpr_exe(), std::string("cdpr")}, std::pair{servod, std::string("cdpr-servod")}}) {
    const RunResult r = run(exe + " --version");
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
    EXPECT_EQ(r.out, name + " " + version + "\n");
  }
}

}  // namespace
}  // namespace cdpr::test
