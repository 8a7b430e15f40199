// scripts/lcm-spy starts the spy (under a virtual X server) with the project's type jar on the
// class path: it must find every generated type and run until stopped, with no Java exception.
// Without CDPR_LCM_JAR it finds the jar by itself, in a checkout's build tree
// (build/<preset>/lcm/) or beside an installed copy of the script (PREFIX/share/java/); that
// lookup is checked through --print-classpath, which starts no GUI.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

/// Output (stdout and stderr) and exit status of a shell command.
std::string run_shell(const std::string& cmd) {
  std::string out;
  if (FILE* p = ::popen((cmd + " 2>&1; echo \"exit=$?\"").c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
    ::pclose(p);
  }
  return out;
}

/// A scratch directory holding a copy of scripts/lcm-spy at `script` (relative) and an empty
/// stand-in type jar at `jar` (relative): the lookup reads only the paths.
std::filesystem::path layout(const std::string& name, const std::string& script, const std::string& jar) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(testing::TempDir()) / ("lcm_spy_" + name);
  fs::remove_all(root);
  fs::create_directories((root / script).parent_path());
  fs::copy_file(CDPR_SOURCE_DIR "/scripts/lcm-spy", root / script);
  if (!jar.empty()) {
    fs::create_directories((root / jar).parent_path());
    std::ofstream(root / jar) << "";
  }
  return root;
}

class LcmSpyLookup : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists("/usr/share/java/lcm.jar")) GTEST_SKIP() << "needs liblcm-java (scripts/setup-deps)";
  }
};

TEST_F(LcmSpyLookup, FindsTheJarOfAPresetBuildInACheckout) {
  const auto root = layout("checkout", "scripts/lcm-spy", "build/release/lcm/cdpr_lcm_types.jar");
  const std::string out = run_shell("env -u CDPR_LCM_JAR '" + (root / "scripts/lcm-spy").string() + "' --print-classpath");
  EXPECT_NE(out.find((root / "build/release/lcm/cdpr_lcm_types.jar").string() + "\n"), std::string::npos) << out;
  EXPECT_NE(out.find("/usr/share/java/lcm.jar:"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=0"), std::string::npos) << out;
}

TEST_F(LcmSpyLookup, FindsTheJarBesideAnInstalledCopy) {
  const auto root = layout("installed", "bin/cdpr-lcm-spy", "share/java/cdpr_lcm_types.jar");
  const std::string out = run_shell("env -u CDPR_LCM_JAR '" + (root / "bin/cdpr-lcm-spy").string() + "' --print-classpath");
  EXPECT_NE(out.find((root / "share/java/cdpr_lcm_types.jar").string() + "\n"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=0"), std::string::npos) << out;
}

TEST_F(LcmSpyLookup, TheBuildTreeOfThisCheckoutHasTheJar) {
  // The documented build puts the jar where the script looks (not only where the tests point it).
  const std::string out = run_shell("env -u CDPR_LCM_JAR '" CDPR_SOURCE_DIR "/scripts/lcm-spy' --print-classpath");
  if (std::string(CDPR_BINARY_DIR).rfind(CDPR_SOURCE_DIR "/build", 0) != 0) GTEST_SKIP() << "build tree outside the checkout";
  EXPECT_NE(out.find("/lcm/cdpr_lcm_types.jar\n"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=0"), std::string::npos) << out;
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
