// Strict config validation: every error class names the file, the line and the key path.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kMinimal = test::kMinimalConfig;
std::string error_of(const std::string& yaml) { return test::config_error(yaml, "test.yaml"); }

TEST(Config, DefaultFileLoadsWithDocumentedValues) {
  const Config c = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  EXPECT_EQ(c.drives.microsteps, 16);
  EXPECT_DOUBLE_EQ(c.drives.gear_ratio, 10.0);
  EXPECT_DOUBLE_EQ((*c.drives.effective_diameter_mm)[2], 69.5);
  EXPECT_FALSE(c.drives.length_at_zero_steps_mm.has_value());
  EXPECT_DOUBLE_EQ(c.robot.home_mm->x(), 470.0);
  EXPECT_DOUBLE_EQ(c.robot.home_mm->y(), 450.0);
  EXPECT_EQ(c.vision.excess_red_threshold, 38);
  ASSERT_EQ(c.vision.fixed_landmarks.size(), 2u);
  EXPECT_EQ(c.vision.fixed_landmarks[1].name, "pulley_ur");
}

TEST(Config, SimFileLoads) { EXPECT_NO_THROW(load_config(CDPR_SOURCE_DIR "/config/sim.yaml")); }

TEST(Config, MinimalConfigGetsDesignDefaults) {
  const Config c = parse_config(kMinimal, "m.yaml");
  // Home: x = half the upper pulley spacing, y = half the frame height (DESIGN.md).
  EXPECT_DOUBLE_EQ(c.robot.home_mm->x(), 470.0);
  EXPECT_DOUBLE_EQ(c.robot.home_mm->y(), 450.0);
  EXPECT_DOUBLE_EQ((*c.drives.effective_diameter_mm)[0], 63.5 + 6.0);
}

TEST(Config, UnknownKeyNamesFileLineAndPath) {
  EXPECT_EQ(error_of(kMinimal + "drives:\n  microstep: 8\n"),
            "test.yaml:4: drives.microstep: unknown key");
  EXPECT_EQ(error_of(kMinimal + "colour: red\n"), "test.yaml:3: colour: unknown key");
}

TEST(Config, WrongTypeIsAnError) {
  EXPECT_EQ(error_of(kMinimal + "drives:\n  microsteps: sixteen\n"),
            "test.yaml:4: drives.microsteps: expected an integer, got 'sixteen'");
  EXPECT_EQ(error_of(kMinimal + "drives:\n  microsteps: 2.5\n"),
            "test.yaml:4: drives.microsteps: expected an integer, got '2.5'");
  EXPECT_EQ(error_of(kMinimal + "drives:\n  gear_ratio: [1, 2]\n"),
            "test.yaml:4: drives.gear_ratio: expected a number, got a list");
  EXPECT_EQ(error_of("robot:\n  anchors_mm: [[0, 0], [940, 0], [940, 900]]\n"),
            "test.yaml:2: robot.anchors_mm: expected a list of 4 values");
  EXPECT_EQ(error_of(kMinimal + "robot2: 3\nvision: 5\n"), "test.yaml:4: vision: expected a map of keys, got '5'");
}

TEST(Config, OutOfRangeIsAnError) {
  EXPECT_EQ(error_of(kMinimal + "drives:\n  microsteps: 0\n"),
            "test.yaml:4: drives.microsteps: value 0 is out of range [1, 256]");
  EXPECT_EQ(error_of(kMinimal + "drives:\n  direction: [1, 0, 1, 1]\n"),
            "test.yaml:4: drives.direction: each direction must be +1 or -1");
  EXPECT_EQ(error_of(kMinimal + "  pulley_radius_mm: -1\n"),
            "test.yaml:3: robot.pulley_radius_mm: value -1 is out of range [0, 500]");
  EXPECT_EQ(error_of(kMinimal + "  tension_min_N: 50\n  tension_max_N: 10\n"),
            "test.yaml:4: robot.tension_max_N: tension_max_N must exceed tension_min_N");
  EXPECT_EQ(error_of(kMinimal + "vision:\n  measurement: magic\n"),
            "test.yaml:4: vision.measurement: expected one of scale, similarity, homography, pose, auto; got 'magic'");
}

TEST(Config, MissingRequiredIsAnError) {
  EXPECT_EQ(error_of("drives:\n  microsteps: 8\n"), "test.yaml:1: robot: required section is missing");
  EXPECT_EQ(error_of("robot:\n  home_mm: [1, 2]\n"), "test.yaml:2: robot.anchors_mm: required key is missing");
  EXPECT_EQ(error_of(kMinimal + "vision:\n  fixed_landmarks:\n    - {name: a, size_mm: 80}\n"),
            "test.yaml:5: vision.fixed_landmarks[0].center_mm: required key is missing");
}

TEST(Config, NonConvexAnchorsAreAnError) {
  EXPECT_EQ(error_of("robot:\n  anchors_mm: [[0, 0], [940, 0], [400, 400], [0, 900]]\n"),
            "test.yaml:2: robot.anchors_mm: anchors must be listed around a convex polygon");
  EXPECT_EQ(error_of("robot:\n  anchors_mm: [[0, 0], [940, 900], [940, 0], [0, 900]]\n"),
            "test.yaml:2: robot.anchors_mm: the four anchors enclose no area");
}

TEST(Config, SyntaxErrorAndMissingFile) {
  EXPECT_EQ(error_of("robot: [\n"), "test.yaml:2: YAML syntax error: end of sequence flow not found");
  try {
    load_config("/nonexistent/cdpr.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/cdpr.yaml: cannot open file");
  }
}

TEST(Config, DirectoryIsNamedNotARawStreamError) {
  try {
    load_config("/tmp");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/tmp: is a directory, not a config file");
  }
}

TEST(Config, CalibrationFileOverridesRobotAndDrives) {
  const std::string dir = testing::TempDir();
  {
    std::ofstream cal(dir + "/cal.yaml");
    cal << "robot:\n  anchors_mm: [[0, 0], [941, 1], [939, 902], [1, 899]]\n"
           "drives:\n  effective_diameter_mm: [69.0, 69.1, 69.2, 69.3]\n"
           "sigma:\n  robot: {anchors_mm: [[0, 0], [0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]}\n"
           "fit: {usable: true}\n";
  }
  {
    std::ofstream main(dir + "/main.yaml");
    main << kMinimal << "drives:\n  microsteps: 8\ncalibration_file: cal.yaml\n";
  }
  const Config c = load_config(dir + "/main.yaml");
  EXPECT_EQ(c.calibration_file, dir + "/cal.yaml");
  EXPECT_DOUBLE_EQ(c.robot.anchors_mm[1].x(), 941.0);
  EXPECT_DOUBLE_EQ((*c.drives.effective_diameter_mm)[3], 69.3);
  EXPECT_EQ(c.drives.microsteps, 8);  // kept from the main config
}

TEST(Config, CalibrationFileErrorsNameThatFile) {
  const std::string dir = testing::TempDir();
  {
    std::ofstream cal(dir + "/bad_cal.yaml");
    cal << "robot:\n  anchor_mm: [[0, 0], [941, 1], [939, 902], [1, 899]]\n";
  }
  {
    std::ofstream main(dir + "/main2.yaml");
    main << kMinimal << "calibration_file: bad_cal.yaml\n";
  }
  try {
    load_config(dir + "/main2.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/bad_cal.yaml:2: robot.anchor_mm: unknown key");
  }
}

}  // namespace
}  // namespace cdpr
