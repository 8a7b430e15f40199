// The samples CSV of DESIGN.md: good files parse, bad ones name the row and the column.
#include <gtest/gtest.h>

#include "cdpr/calib/samples.hpp"

namespace cdpr::calib {
namespace {

const char* kHeader = "steps_1,steps_2,steps_3,steps_4,x_mm,y_mm\n";

std::string error_of(const std::string& text) {
  auto r = parse_samples_csv(text, "s.csv");
  return r ? std::string() : r.error().message;
}

TEST(SamplesCsv, ParsesCameraAndStepsOnlyRows) {
  auto r = parse_samples_csv(std::string(kHeader) + "1,-2,3,4,470.5,450.25\n# comment\n\n5,6,7,8,,\n", "s.csv");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].steps[1], -2);
  ASSERT_TRUE((*r)[0].camera_mm.has_value());
  EXPECT_DOUBLE_EQ((*r)[0].camera_mm->y(), 450.25);
  EXPECT_FALSE((*r)[1].camera_mm.has_value());
}

TEST(SamplesCsv, ColumnsInAnyOrderAndOptionalSigmas) {
  auto r = parse_samples_csv("x_mm,y_mm,steps_4,steps_3,steps_2,steps_1,sigma_x_mm,sigma_y_mm\n1,2,4,3,2,1,0.2,0.3\n",
                             "s.csv");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ((*r)[0].steps[0], 1);
  EXPECT_EQ((*r)[0].steps[3], 4);
  ASSERT_TRUE((*r)[0].camera_sigma_mm.has_value());
  EXPECT_DOUBLE_EQ((*r)[0].camera_sigma_mm->y(), 0.3);
}

TEST(SamplesCsv, RoundTripsThroughFormat) {
  std::vector<CalibrationSample> s(2);
  s[0].steps = {1, 2, 3, -4};
  s[0].camera_mm = Eigen::Vector2d(0.1, 1234.5678901234);
  s[1].steps = {5, 6, 7, 8};
  auto r = parse_samples_csv(format_samples_csv(s), "s.csv");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ((*r)[0].steps, s[0].steps);
  EXPECT_EQ(*(*r)[0].camera_mm, *s[0].camera_mm);
  EXPECT_FALSE((*r)[1].camera_mm.has_value());
}

TEST(SamplesCsv, MissingColumnIsNamed) {
  EXPECT_EQ(error_of("steps_1,steps_2,steps_3,x_mm,y_mm\n1,2,3,4,5\n"), "s.csv:1: missing column steps_4");
  EXPECT_EQ(error_of("steps_1,steps_2,steps_3,steps_4,x_mm,y_mm,z\n"), "s.csv:1: unknown column 'z'");
}

TEST(SamplesCsv, TextInANumberNamesRowAndColumn) {
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5,6\n1,2,three,4,5,6\n"),
            "s.csv:3: row 1, column steps_3: expected an integer number of steps, got 'three'");
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5,6\n1,2,3,4,5,6mm\n"),
            "s.csv:3: row 1, column y_mm: expected a number, got '6mm'");
}

TEST(SamplesCsv, NanAndInfinityNameRowAndColumn) {
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,nan,6\n"), "s.csv:2: row 0, column x_mm: not a finite number ('nan')");
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5,6\n1,2,3,4,5,-inf\n"),
            "s.csv:3: row 1, column y_mm: not a finite number ('-inf')");
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5,6\n1,2,3,99999999999999999999,5,6\n"),
            "s.csv:3: row 1, column steps_4: expected an integer number of steps, got '99999999999999999999'");
}

TEST(SamplesCsv, ShapeErrors) {
  EXPECT_EQ(error_of(""), "s.csv: no header line (expected steps_1,steps_2,steps_3,steps_4,x_mm,y_mm)");
  EXPECT_EQ(error_of(kHeader), "s.csv: no data rows after the header");
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5\n"), "s.csv:2: row 0: 5 fields, the header has 6");
  EXPECT_EQ(error_of(std::string(kHeader) + "1,2,3,4,5,\n"),
            "s.csv:2: row 0, column y_mm: empty while the other coordinate is given (leave both empty)");
  EXPECT_EQ(error_of(std::string(kHeader) + ",2,3,4,5,6\n"), "s.csv:2: row 0, column steps_1: empty (motor steps are required)");
  EXPECT_EQ(error_of("steps_1,steps_2,steps_3,steps_4,x_mm,y_mm,sigma_x_mm,sigma_y_mm\n1,2,3,4,5,6,0,1\n"),
            "s.csv:2: row 0, column sigma_x_mm: a sigma must be positive");
}

TEST(SamplesCsv, UnreadableFile) {
  auto r = read_samples_csv("/nonexistent/samples.csv");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().message, "/nonexistent/samples.csv: cannot open samples file");
}

TEST(SamplesCsv, CableStatesRoundTripAndBadLettersAreRefused) {
  std::vector<CalibrationSample> s(2);
  s[0].steps = {1, 2, 3, 4};
  s[0].camera_mm = Eigen::Vector2d(470, 450);
  s[0].cable_state = {CableState::taut, CableState::taut, CableState::slack, CableState::slack};
  s[1].steps = {5, 6, 7, 8};
  const std::string text = format_samples_csv(s);
  EXPECT_NE(text.find(",cable_states"), std::string::npos);
  EXPECT_NE(text.find(",ttss"), std::string::npos);
  auto r = parse_samples_csv(text, "s.csv");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ((*r)[0].cable_state, s[0].cable_state);
  EXPECT_EQ((*r)[1].cable_state, s[1].cable_state);  // all unknown ("uuuu")
  EXPECT_EQ(format_samples_csv({s[1]}).find("cable_states"), std::string::npos);  // only when known

  const std::string bad = error_of("steps_1,steps_2,steps_3,steps_4,x_mm,y_mm,cable_states\n1,2,3,4,1,2,ttsx\n");
  EXPECT_NE(bad.find("row 0, column cable_states"), std::string::npos) << bad;
  EXPECT_FALSE(error_of("steps_1,steps_2,steps_3,steps_4,x_mm,y_mm,cable_states\n1,2,3,4,1,2,tts\n").empty());
}

}  // namespace
}  // namespace cdpr::calib
