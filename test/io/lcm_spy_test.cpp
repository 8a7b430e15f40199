// scripts/lcm-spy starts the spy (under a virtual X server) with the project's type jar on the
// class path: it must find every generated type and run until stopped, with no Java exception.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

TEST(LcmSpy, StartsWithTheProjectTypes) {
  if (std::system("command -v xvfb-run >/dev/null 2>&1 && command -v java >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "needs xvfb-run and java (scripts/setup-deps installs them)";
  }
  const std::string jar = CDPR_BINARY_DIR "/lcm/cdpr_lcm_types.jar";
  ASSERT_TRUE(std::filesystem::exists(jar)) << "build target cdpr_lcm_jar first";
  int types = 0;
  for (const auto& e : std::filesystem::directory_iterator(CDPR_SOURCE_DIR "/lcm")) {
    types += e.path().extension() == ".lcm" ? 1 : 0;
  }
  // timeout ends the spy; exit status 124 means it was still running (it started fine).
  const std::string cmd = "CDPR_LCM_JAR='" + jar + "' timeout 8 xvfb-run -a '" CDPR_SOURCE_DIR
                          "/scripts/lcm-spy' --lcm-url 'udpm://239.255.76.67:7615?ttl=0' 2>&1; echo \"exit=$?\"";
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
    ::pclose(p);
  }
  EXPECT_NE(out.find("Found " + std::to_string(types) + " LCM types"), std::string::npos) << out;
  EXPECT_EQ(out.find("Exception"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=124"), std::string::npos) << out;
}

TEST(LcmSpy, MissingTypeJarIsAClearError) {
  const std::string cmd = "CDPR_LCM_JAR=/nonexistent.jar '" CDPR_SOURCE_DIR "/scripts/lcm-spy' 2>&1; echo \"exit=$?\"";
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
    ::pclose(p);
  }
  EXPECT_NE(out.find("cdpr_lcm_types.jar not found"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=2"), std::string::npos) << out;
}

}  // namespace
