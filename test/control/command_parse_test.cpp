// Commands are untrusted input (they arrive over LCM): a refusal names what was wrong and never
// echoes more than a bounded piece of what was sent.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cdpr/control/controller.hpp"

namespace cdpr::control {
namespace {

TEST(CommandParse, UnknownNameIsEchoedAtMost64Characters) {
  const std::string huge(200'000, 'x');
  auto r = parse_command(1, huge, {}, "");
  ASSERT_FALSE(r);
  const std::string& m = r.error().message;
  EXPECT_LT(m.size(), 300u) << "the reason must not carry the whole name";
  EXPECT_NE(m.find(std::string(64, 'x') + "... (200000 bytes)"), std::string::npos) << m.substr(0, 200);
  EXPECT_EQ(m.find(std::string(65, 'x')), std::string::npos);
  auto short_name = parse_command(2, "dance", {}, "");
  ASSERT_FALSE(short_name);
  EXPECT_NE(short_name.error().message.find("unknown command 'dance'"), std::string::npos);
}

// Found by fuzzing the daemon's command path: a name with a newline or NUL in it made the refusal
// (the ack's reason, the daemon's log line) more than one line.
TEST(CommandParse, UnknownNameShowsControlAndNonAsciiBytesEscaped) {
  auto r = parse_command(1, std::string("go\nto\0\x7f\xc3", 8), {}, "");
  ASSERT_FALSE(r);
  const std::string& m = r.error().message;
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_EQ(m.find('\0'), std::string::npos) << m;
  EXPECT_NE(m.find("unknown command 'go\\x0ato\\x00\\x7f\\xc3'"), std::string::npos) << m;
}

}  // namespace
}  // namespace cdpr::control

namespace cdpr::control {
namespace {

TEST(CommandParse, ScanCarriesThePlanAndTheOutputFolder) {
  const std::string text = scan_command_text("/p/PLAN.csv", "/p/out");
  auto ok = parse_command(1, "scan", {}, text);
  ASSERT_TRUE(ok.has_value()) << ok.error().message;
  EXPECT_EQ(ok->kind, CommandKind::scan);
  auto parts = split_scan_command_text(ok->text);
  ASSERT_TRUE(parts.has_value());
  EXPECT_EQ(parts->first, "/p/PLAN.csv");
  EXPECT_EQ(parts->second, "/p/out");
  const double speed[] = {15.0};
  EXPECT_TRUE(parse_command(2, "scan", speed, text).has_value());
  for (const char* bad : {"", "/p/PLAN.csv", "/p/PLAN.csv\n", "\n/p/out", "/a\n/b\n/c"}) {
    auto r = parse_command(3, "scan", {}, bad);
    ASSERT_FALSE(r.has_value()) << bad;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << r.error().message;
  }
  const double zero[] = {0.0};
  EXPECT_FALSE(parse_command(4, "scan", zero, text).has_value());
}

}  // namespace
}  // namespace cdpr::control
