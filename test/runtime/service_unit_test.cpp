// config/cdpr-servod.service must pass `systemd-analyze verify` with no complaint. The unit's
// ExecStart names the installed binary, which a build machine does not have, so the test
// verifies a temp copy whose ExecStart points at an executable stand-in; a copy with broken
// directives must draw complaints (so a silent verify means something).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) {
    s.replace(at, from.size(), to);
  }
  return s;
}

/// Output of `systemd-analyze verify unit` (stdout and stderr together).
std::string verify(const fs::path& unit) {
  const std::string cmd = "systemd-analyze verify '" + unit.string() + "' 2>&1";
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
    ::pclose(p);
  }
  return out;
}

class ServiceUnit : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::system("command -v systemd-analyze >/dev/null 2>&1") != 0) GTEST_SKIP() << "no systemd-analyze";
    dir_ = tmp_.path();
    standin_ = dir_ / "cdpr-servod";
    std::ofstream(standin_) << "#!/bin/sh\nexit 0\n";
    fs::permissions(standin_, fs::perms::owner_all);
    unit_text_ = read_file(CDPR_SOURCE_DIR "/config/cdpr-servod.service");
  }
  fs::path write_unit(const std::string& text) {
    const fs::path p = dir_ / "cdpr-servod.service";
    std::ofstream(p) << text;
    return p;
  }

  const cdpr::test::TempDir tmp_{"cdpr-unit-"};
  fs::path dir_, standin_;
  std::string unit_text_;
};

TEST_F(ServiceUnit, HasTheRequiredSettings) {
  for (const char* line : {"Type=notify", "WatchdogSec=", "Restart=on-failure", "LimitRTPRIO=",
                           "SupplementaryGroups=video dialout", "DeviceAllow=char-video4linux rw",
                           "ProtectSystem=strict", "StateDirectory=cdpr-servo", "DynamicUser=yes",
                           "ExecStart=/usr/local/bin/cdpr-servod --config /etc/cdpr-servo/config.yaml"}) {
    EXPECT_NE(unit_text_.find(line), std::string::npos) << line;
  }
}

TEST_F(ServiceUnit, VerifiesCleanWithAStandInBinary) {
  const std::string text = replace_all(unit_text_, "/usr/local/bin/cdpr-servod", standin_.string());
  ASSERT_NE(text, unit_text_);
  EXPECT_EQ(verify(write_unit(text)), "");
}

TEST_F(ServiceUnit, VerifyComplainsAboutBrokenDirectives) {
  std::string text = replace_all(unit_text_, "/usr/local/bin/cdpr-servod", standin_.string());
  text = replace_all(text, "Type=notify", "Type=notifyy");
  text = replace_all(text, "WatchdogSec=", "WatchdogSecs=");
  const std::string out = verify(write_unit(text));
  EXPECT_NE(out.find("notifyy"), std::string::npos) << out;
  EXPECT_NE(out.find("WatchdogSecs"), std::string::npos) << out;
}

TEST_F(ServiceUnit, VerifyComplainsAboutAMissingBinary) {
  const std::string text = replace_all(unit_text_, "/usr/local/bin/cdpr-servod", (dir_ / "missing").string());
  EXPECT_NE(verify(write_unit(text)).find("not executable"), std::string::npos);
}

}  // namespace
