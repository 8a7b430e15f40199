// Board settings against the robot model: a factory-fresh board differs in $100-$133 (and
// grblHAL's $376 rotary mask); writing the expected values through the link makes them match.
#include "grbl_fixture.hpp"

#include "cdpr/io/grbl_settings.hpp"

namespace cdpr::test {
namespace {

TEST(GrblSettings, ExpectedValuesFollowTheModelAndAxisLetters) {
  Config cfg = fast_config();
  cfg.board.axis_letters = "XYZB";
  const RobotModel m = model_of(cfg);
  const auto e = io::expected_grbl_settings(m, cfg.board, true);
  EXPECT_DOUBLE_EQ(e.at(100), m.steps_per_mm(0));
  EXPECT_DOUBLE_EQ(e.at(104), m.steps_per_mm(3));  // B is the fifth axis: $104
  EXPECT_EQ(e.count(103), 0u);
  EXPECT_DOUBLE_EQ(e.at(111), 60000.0);
  EXPECT_DOUBLE_EQ(e.at(124), 20000.0);
  EXPECT_DOUBLE_EQ(e.at(130), 1900.0);
  EXPECT_DOUBLE_EQ(e.at(376), 0.0);
  EXPECT_EQ(io::format_grbl_setting(100, 146.559947), "$100=146.5599");
  EXPECT_EQ(io::format_grbl_setting(376, 0), "$376=0");
  EXPECT_EQ(io::format_grbl_setting(120, 500), "$120=500.000");
}

TEST(GrblSettings, ComparisonUsesThePrintedPrecision) {
  const std::map<int, double> expected{{100, 146.55994}, {110, 6000}, {376, 0}};
  const auto same = io::check_grbl_settings(expected, {{100, 146.560}, {110, 6000}});
  EXPECT_TRUE(same[0].matches);
  EXPECT_TRUE(same[1].matches);
  EXPECT_TRUE(same[2].matches);  // classic grbl has no $376: nothing to fix
  const auto off = io::check_grbl_settings(expected, {{100, 146.57}, {110, 5000}, {376, 1}});
  EXPECT_FALSE(off[0].matches);
  EXPECT_FALSE(off[1].matches);
  EXPECT_FALSE(off[2].matches);
  const auto missing = io::check_grbl_settings({{101, 1.0}}, {});
  EXPECT_FALSE(missing[0].matches);
  EXPECT_FALSE(missing[0].actual.has_value());
}

TEST(GrblSettings, FactoryBoardIsFixedByWritingThroughTheLink) {
  Config cfg = fast_config();
  const RobotModel m = model_of(cfg);
  SimBoardConfig sb;
  sb.preload_settings = false;
  auto sim = sim::GrblSim::start(sim::grbl_sim_options(sb, &m, &cfg.board));
  ASSERT_TRUE(sim);
  cfg.board.port = (*sim)->port_path();
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_TRUE(link) << link.error().message;
  auto actual = (*link)->read_settings();
  ASSERT_TRUE(actual) << actual.error().message;
  EXPECT_DOUBLE_EQ(actual->at(100), 250.0);
  const auto expected = io::expected_grbl_settings(m, cfg.board, (*link)->info().grblhal);
  int differ = 0;
  for (const auto& c : io::check_grbl_settings(expected, *actual)) {
    if (c.matches) continue;
    ++differ;
    ASSERT_TRUE((*link)->command(io::format_grbl_setting(c.number, c.expected)));
  }
  EXPECT_EQ(differ, 17);  // 4 x ($100, $110, $120, $130) + $376
  auto after = (*link)->read_settings();
  ASSERT_TRUE(after);
  for (const auto& c : io::check_grbl_settings(expected, *after)) EXPECT_TRUE(c.matches) << c.number;
  EXPECT_NEAR((*sim)->setting(100), m.steps_per_mm(0), 1e-4);
  // A rejected write is reported with the code's meaning, and the link stays usable.
  auto bad = (*link)->command("$999=1");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("error:3"), std::string::npos) << bad.error().message;
  EXPECT_TRUE((*link)->command("$G"));
}

}  // namespace
}  // namespace cdpr::test
