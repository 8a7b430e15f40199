// Table-driven tests of the grbl line parsers: status reports in any order, with missing
// fields, WPos instead of MPos, garbage mixed in; line classification; [OPT:]; G1 formatting.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "cdpr/io/grbl_protocol.hpp"

namespace cdpr {
namespace {

struct StatusCase {
  const char* line;
  bool ok;
  io::GrblState state;
  int axes;
  double x;       // first coordinate of MPos or WPos
  bool wpos;
  int planner_free;  // -1: no Bf
};

class StatusTable : public ::testing::TestWithParam<StatusCase> {};

TEST_P(StatusTable, ParsesOrRejects) {
  const StatusCase c = GetParam();
  auto st = io::parse_status(c.line);
  ASSERT_EQ(st.has_value(), c.ok) << c.line << (st ? "" : " -> " + st.error().message);
  if (!c.ok) {
    EXPECT_FALSE(st.error().message.empty());
    return;
  }
  EXPECT_EQ(st->state, c.state) << c.line;
  EXPECT_EQ(st->axes, c.axes) << c.line;
  EXPECT_EQ(st->has_wpos, c.wpos);
  if (c.axes > 0) {
    EXPECT_DOUBLE_EQ(c.wpos ? st->wpos_mm[0] : st->mpos_mm[0], c.x);
  }
  EXPECT_EQ(st->has_buffer, c.planner_free >= 0);
  if (c.planner_free >= 0) {
    EXPECT_EQ(st->planner_blocks_free, c.planner_free);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Lines, StatusTable,
    ::testing::Values(
        StatusCase{"<Idle|MPos:0.000,0.000,0.000,0.000|Bf:15,128|FS:0,0>", true, io::GrblState::idle, 4, 0.0, false, 15},
        StatusCase{"<Run|MPos:-12.500,3.250,1.000,-7.125|FS:1200,0>", true, io::GrblState::run, 4, -12.5, false, -1},
        // Fields in another order.
        StatusCase{"<Idle|FS:0,0|Bf:35,1023|MPos:1.000,2.000,3.000,4.000>", true, io::GrblState::idle, 4, 1.0, false, 35},
        StatusCase{"<Bf:3,10|MPos:5.5,0,0,0|Run>", true, io::GrblState::run, 4, 5.5, false, 3},
        // Missing fields: state only, no position.
        StatusCase{"<Idle>", true, io::GrblState::idle, 0, 0, false, -1},
        StatusCase{"<Hold:0|MPos:1,2,3>", true, io::GrblState::hold, 3, 1.0, false, -1},
        StatusCase{"<Hold:1|WPos:9.000,8.000,7.000,6.000|WCO:1.000,1.000,1.000,1.000>", true, io::GrblState::hold, 4, 9.0,
                   true, -1},
        // WPos instead of MPos, WCO separately.
        StatusCase{"<Jog|WPos:-1.000,2.000,3.000,4.000|F:500>", true, io::GrblState::jog, 4, -1.0, true, -1},
        StatusCase{"<Alarm|MPos:0,0,0,0|Pn:XZ|Ov:100,100,100|A:SF>", true, io::GrblState::alarm, 4, 0.0, false, -1},
        StatusCase{"<Door:2|MPos:0,0,0,0,0,0|Ln:99>", true, io::GrblState::door, 6, 0.0, false, -1},
        StatusCase{"  <Idle|MPos:1,1,1,1>  ", true, io::GrblState::idle, 4, 1.0, false, -1},
        // Rejected: not a report, broken numbers, garbage inside, two states, both positions.
        StatusCase{"Idle|MPos:0,0,0,0", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:0,0,0,0", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<MPos:0,0,0,0|FS:0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:1.0x0,2,3,4>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:1,,3,4>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:nan,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|Run|MPos:0,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:0,0,0,0|WPos:0,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:0,0,0,0|WCO:0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|Bf:15>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle||MPos:0,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Idle|MPos:0,0,0,0|Bf:15,128><Run>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Walking|MPos:0,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1},
        StatusCase{"<Hold:x|MPos:0,0,0,0>", false, io::GrblState::unknown, 0, 0, false, -1}));

TEST(GrblLines, GarbageBytesAreRemovedBeforeClassifying) {
  char line[] = "\xff\x01o\x80k\x7f";
  const std::size_t n = io::clean_line(line, std::strlen(line));
  EXPECT_EQ(std::string(line, n), "ok");
  char status[] = "<Idle|MPos:1.000,\xfe" "2.000,3.000,4.000>";
  const std::size_t m = io::clean_line(status, std::strlen(status));
  auto st = io::parse_status(std::string_view(status, m));
  ASSERT_TRUE(st);
  EXPECT_DOUBLE_EQ(st->mpos_mm[1], 2.0);
}

struct LineCase {
  const char* line;
  io::GrblLineKind kind;
  int code;
};

class LineTable : public ::testing::TestWithParam<LineCase> {};

TEST_P(LineTable, Classifies) {
  const LineCase c = GetParam();
  const io::GrblLine g = io::classify_line(c.line);
  EXPECT_EQ(static_cast<int>(g.kind), static_cast<int>(c.kind)) << c.line;
  EXPECT_EQ(g.code, c.code) << c.line;
}

INSTANTIATE_TEST_SUITE_P(
    Lines, LineTable,
    ::testing::Values(LineCase{"ok", io::GrblLineKind::ok, 0}, LineCase{" ok ", io::GrblLineKind::ok, 0},
                      LineCase{"error:8", io::GrblLineKind::error, 8}, LineCase{"error:x", io::GrblLineKind::other, 0},
                      LineCase{"ALARM:1", io::GrblLineKind::alarm, 1}, LineCase{"ALARM:", io::GrblLineKind::other, 0},
                      LineCase{"<Idle|MPos:0,0,0,0>", io::GrblLineKind::status, 0},
                      LineCase{"[MSG:'$H'|'$X' to unlock]", io::GrblLineKind::message, 0},
                      LineCase{"[OPT:V,15,128]", io::GrblLineKind::feedback, 0},
                      LineCase{"Grbl 1.1h ['$' for help]", io::GrblLineKind::welcome, 0},
                      LineCase{"GrblHAL 1.1f ['$' or '$HELP' for help]", io::GrblLineKind::welcome, 0},
                      LineCase{"Grbl is great", io::GrblLineKind::other, 0},
                      LineCase{"$100=160.000", io::GrblLineKind::setting, 100}, LineCase{"$1x=2", io::GrblLineKind::other, 0},
                      LineCase{"okay", io::GrblLineKind::other, 0}, LineCase{"#%&*", io::GrblLineKind::other, 0},
                      LineCase{"", io::GrblLineKind::empty, 0}));

TEST(GrblLines, WelcomeAndOptionsGiveFirmwareAndBufferSize) {
  auto w = io::parse_welcome("GrblHAL 1.1f ['$' or '$HELP' for help]");
  ASSERT_TRUE(w);
  EXPECT_TRUE(w->grblhal);
  EXPECT_EQ(w->version, "1.1f");
  auto c = io::parse_welcome("Grbl 1.1h ['$' for help]");
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->grblhal);
  EXPECT_EQ(c->version, "1.1h");
  auto o = io::parse_opt("OPT:VNMHL,35,1024");
  ASSERT_TRUE(o);
  EXPECT_EQ(o->planner_blocks.value_or(0), 35);
  EXPECT_EQ(o->rx_buffer_bytes.value_or(0), 1024);
  auto old = io::parse_opt("OPT:V");  // old builds report no sizes: the link assumes 127
  ASSERT_TRUE(old);
  EXPECT_FALSE(old->rx_buffer_bytes);
  EXPECT_FALSE(io::parse_opt("VER:1.1h"));
}

TEST(GrblLines, G1IsFormattedShortAndOnTheStepGrid) {
  char buf[96];
  const std::size_t n = io::format_g1(buf, sizeof buf, "XYZA", {1.5, -0.00004, 123.45678, -2.0}, 1234.5);
  EXPECT_EQ(std::string(buf, n), "G1X1.5Y0Z123.4568A-2F1234.5\n");
  EXPECT_EQ(io::format_g1(buf, sizeof buf, "XYZA", {1, 2, 3, std::nan("")}, 100), 0u);
  EXPECT_EQ(io::format_g1(buf, sizeof buf, "XYZA", {1, 2, 3, 4}, 0), 0u);
  EXPECT_EQ(io::format_g1(buf, 10, "XYZA", {1, 2, 3, 4}, 100), 0u);
}

TEST(GrblLines, CodesHaveMeanings) {
  EXPECT_NE(io::grbl_error_text(8).find("idle"), std::string::npos);
  EXPECT_NE(io::grbl_alarm_text(3).find("reset"), std::string::npos);
  EXPECT_EQ(io::grbl_error_text(999), "grbl error 999");
}

}  // namespace
}  // namespace cdpr
