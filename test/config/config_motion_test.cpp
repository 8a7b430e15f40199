// The `motion:` section: defaults, documented values, and every error class it can raise.
#include <gtest/gtest.h>

#include <string>

#include "cdpr/config/config.hpp"

namespace cdpr {
namespace {

const char* kRobot = "robot:\n  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]\n";

std::string motion_error(const std::string& motion_yaml) {
  try {
    parse_config(std::string(kRobot) + "motion:\n" + motion_yaml, "m.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigMotion, AbsentSectionGivesDefaults) {
  const Config c = parse_config(kRobot, "m.yaml");
  EXPECT_DOUBLE_EQ(c.motion.max_speed_mm_s, 100.0);
  EXPECT_DOUBLE_EQ(c.motion.max_accel_mm_s2, 500.0);
  EXPECT_DOUBLE_EQ(c.motion.deviation_tolerance_mm, 0.05);
  EXPECT_DOUBLE_EQ(c.motion.corner_stop_angle_deg, 45.0);
}

TEST(ConfigMotion, DefaultFileDocumentsTheDefaults) {
  const Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  const MotionConfig d;
  EXPECT_DOUBLE_EQ(c.motion.max_speed_mm_s, d.max_speed_mm_s);
  EXPECT_DOUBLE_EQ(c.motion.max_accel_mm_s2, d.max_accel_mm_s2);
  EXPECT_DOUBLE_EQ(c.motion.max_cable_speed_mm_s, d.max_cable_speed_mm_s);
  EXPECT_DOUBLE_EQ(c.motion.deviation_tolerance_mm, d.deviation_tolerance_mm);
  EXPECT_DOUBLE_EQ(c.motion.max_segment_time_s, d.max_segment_time_s);
  EXPECT_DOUBLE_EQ(c.motion.corner_speed_jump_mm_s, d.corner_speed_jump_mm_s);
  EXPECT_DOUBLE_EQ(c.motion.corner_stop_angle_deg, d.corner_stop_angle_deg);
  EXPECT_DOUBLE_EQ(c.motion.feasibility_step_mm, d.feasibility_step_mm);
  EXPECT_NO_THROW(load_config(CDPR_SOURCE_DIR "/config/sim.yaml"));
}

TEST(ConfigMotion, ValuesAreRead) {
  const Config c = parse_config(std::string(kRobot) +
                                    "motion:\n  max_speed_mm_s: 20\n  corner_speed_jump_mm_s: 0\n"
                                    "  deviation_tolerance_mm: 0.02\n",
                                "m.yaml");
  EXPECT_DOUBLE_EQ(c.motion.max_speed_mm_s, 20.0);
  EXPECT_DOUBLE_EQ(c.motion.corner_speed_jump_mm_s, 0.0);
  EXPECT_DOUBLE_EQ(c.motion.deviation_tolerance_mm, 0.02);
}

TEST(ConfigMotion, UnknownKeyIsAnError) {
  EXPECT_EQ(motion_error("  max_speed: 10\n"), "m.yaml:4: motion.max_speed: unknown key");
}

TEST(ConfigMotion, WrongTypeIsAnError) {
  EXPECT_EQ(motion_error("  max_accel_mm_s2: fast\n"),
            "m.yaml:4: motion.max_accel_mm_s2: expected a number, got 'fast'");
  EXPECT_EQ(motion_error("  max_accel_mm_s2: [1, 2]\n").substr(0, 32), "m.yaml:4: motion.max_accel_mm_s2");
}

TEST(ConfigMotion, OutOfRangeIsAnError) {
  EXPECT_NE(motion_error("  max_speed_mm_s: 0\n").find("m.yaml:4: motion.max_speed_mm_s: value 0 is out of range"),
            std::string::npos);
  EXPECT_NE(motion_error("  deviation_tolerance_mm: -0.05\n")
                .find("m.yaml:4: motion.deviation_tolerance_mm: value -0.05 is out of range"),
            std::string::npos);
  EXPECT_NE(motion_error("  corner_stop_angle_deg: 200\n")
                .find("m.yaml:4: motion.corner_stop_angle_deg: value 200 is out of range [0, 180]"),
            std::string::npos);
  EXPECT_NE(motion_error("  max_segment_time_s: 0\n").find("motion.max_segment_time_s: value 0 is out of range"),
            std::string::npos);
}

TEST(ConfigMotion, SectionMustBeAMap) {
  try {
    parse_config(std::string(kRobot) + "motion: 5\n", "m.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "m.yaml:3: motion: expected a map of keys, got '5'");
  }
}

}  // namespace
}  // namespace cdpr
