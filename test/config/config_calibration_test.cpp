// The `calibration:` section: defaults, values, and every error class naming file, line, key.
#include <gtest/gtest.h>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kRobot = test::kMinimalConfig;
std::string error_of(const std::string& section) { return test::config_error(kRobot + section, "c.yaml"); }

TEST(ConfigCalibration, DefaultsAndDocumentedFile) {
  const Config c = parse_config(kRobot, "c.yaml");
  EXPECT_EQ(c.calibration.mode, "auto");
  EXPECT_EQ(c.calibration.min_samples, 20);
  const Config d = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  EXPECT_DOUBLE_EQ(d.calibration.max_rms_mm, 0.5);
  EXPECT_DOUBLE_EQ(d.calibration.robust_loss_scale, 3.0);
  EXPECT_NO_THROW(load_config(CDPR_SOURCE_DIR "/config/sim.yaml"));
}

TEST(ConfigCalibration, ReadsValues) {
  const Config c = parse_config(kRobot + "calibration:\n  mode: steps_only\n  min_samples: 12\n  fit_pulley_radius: true\n",
                                "c.yaml");
  EXPECT_EQ(c.calibration.mode, "steps_only");
  EXPECT_EQ(c.calibration.min_samples, 12);
  EXPECT_TRUE(c.calibration.fit_pulley_radius);
}

TEST(ConfigCalibration, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of("calibration:\n  mode: laser\n"),
            "c.yaml:4: calibration.mode: expected one of auto, camera, steps_only; got 'laser'");
  EXPECT_NE(error_of("calibration:\n  min_samples: many\n").find("c.yaml:4: calibration.min_samples:"), std::string::npos);
  EXPECT_NE(error_of("calibration:\n  min_spread_fraction: 1.5\n").find("c.yaml:4: calibration.min_spread_fraction:"),
            std::string::npos);
  EXPECT_NE(error_of("calibration:\n  camera_sigma_mm: 0\n").find("calibration.camera_sigma_mm:"), std::string::npos);
  EXPECT_NE(error_of("calibration:\n  loss: huber\n").find("calibration.loss"), std::string::npos);
  EXPECT_NE(error_of("calibration:\n  max_rms_mm: 3\n  max_residual_mm: 1\n")
                .find("calibration.max_residual_mm: max_residual_mm must be at least max_rms_mm"),
            std::string::npos);
  EXPECT_NE(error_of("calibration:\n  fit_pulley_radius: maybe\n").find("calibration.fit_pulley_radius:"),
            std::string::npos);
}

}  // namespace
}  // namespace cdpr
