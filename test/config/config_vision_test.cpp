// vision: and camera: config sections: defaults equal the documented files, and every error
// class names the file, the line and the key path.
#include <gtest/gtest.h>

#include <string>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kMinimal = test::kMinimalConfig;
std::string error_of(const std::string& extra) { return test::config_error(kMinimal + extra, "t.yaml"); }

TEST(ConfigVision, DefaultsMatchTheDocumentedFiles) {
  const Config m = parse_config(kMinimal, "m.yaml");
  EXPECT_EQ(m.vision.excess_red_threshold, 38);
  EXPECT_EQ(m.vision.measurement, "auto");
  EXPECT_EQ(m.vision.fixed_landmarks.size(), 2u);
  for (const char* f : {"/config/default.yaml", "/config/sim.yaml"}) {
    SCOPED_TRACE(f);
    const Config d = load_config(std::string(CDPR_SOURCE_DIR) + f);
    EXPECT_EQ(d.vision.excess_red_threshold, m.vision.excess_red_threshold);
    EXPECT_DOUBLE_EQ(d.vision.min_landmark_px, m.vision.min_landmark_px);
    EXPECT_DOUBLE_EQ(d.vision.max_landmark_px, m.vision.max_landmark_px);
    EXPECT_DOUBLE_EQ(d.vision.square_tolerance, m.vision.square_tolerance);
    EXPECT_EQ(d.vision.erode_iterations, m.vision.erode_iterations);
    EXPECT_DOUBLE_EQ(d.vision.edge_window_px, m.vision.edge_window_px);
    EXPECT_EQ(d.vision.refine_luma, m.vision.refine_luma);
    EXPECT_EQ(d.vision.tracking, m.vision.tracking);
    EXPECT_DOUBLE_EQ(d.vision.tracking_margin_px, m.vision.tracking_margin_px);
    EXPECT_DOUBLE_EQ(d.vision.fixed_moved_px, m.vision.fixed_moved_px);
    EXPECT_EQ(d.vision.fixed_refit_frames, m.vision.fixed_refit_frames);
  }
}

TEST(ConfigVision, ReadsEveryKey) {
  const Config c = parse_config(std::string(kMinimal) + R"(vision:
  excess_red_threshold: 30
  measurement: homography
  min_landmark_px: 30
  max_landmark_px: 300
  square_tolerance: 0.1
  erode_iterations: 2
  edge_window_px: 2.5
  refine_luma: false
  tracking: false
  tracking_margin_px: 60
  fixed_moved_px: 0.5
  fixed_refit_frames: 7
)", "v.yaml");
  EXPECT_EQ(c.vision.excess_red_threshold, 30);
  EXPECT_EQ(c.vision.measurement, "homography");
  EXPECT_DOUBLE_EQ(c.vision.min_landmark_px, 30);
  EXPECT_DOUBLE_EQ(c.vision.max_landmark_px, 300);
  EXPECT_DOUBLE_EQ(c.vision.square_tolerance, 0.1);
  EXPECT_EQ(c.vision.erode_iterations, 2);
  EXPECT_DOUBLE_EQ(c.vision.edge_window_px, 2.5);
  EXPECT_FALSE(c.vision.refine_luma);
  EXPECT_FALSE(c.vision.tracking);
  EXPECT_DOUBLE_EQ(c.vision.tracking_margin_px, 60);
  EXPECT_DOUBLE_EQ(c.vision.fixed_moved_px, 0.5);
  EXPECT_EQ(c.vision.fixed_refit_frames, 7);
}

TEST(ConfigVision, ErrorsNameFileLineAndKey) {
  EXPECT_NE(error_of("vision:\n  measurement: best\n").find("t.yaml:4: vision.measurement: expected one of"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  min_landmark_px: 1\n").find("vision.min_landmark_px: value 1 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  min_landmark_px: 50\n  max_landmark_px: 40\n").find("vision.max_landmark_px: must be at least"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  square_tolerance: 2\n").find("vision.square_tolerance"), std::string::npos);
  EXPECT_NE(error_of("vision:\n  erode_iterations: 1.5\n").find("vision.erode_iterations: expected an integer"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  edge_window_px: 0.5\n").find("vision.edge_window_px"), std::string::npos);
  EXPECT_NE(error_of("vision:\n  refine_luma: maybe\n").find("vision.refine_luma: expected true or false"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  tracking: 3\n").find("vision.tracking"), std::string::npos);
  EXPECT_NE(error_of("vision:\n  tracking_margin_px: 1\n").find("vision.tracking_margin_px"), std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_moved_px: 0\n").find("t.yaml:4: vision.fixed_moved_px: value 0 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_moved_px: far\n").find("vision.fixed_moved_px"), std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_refit_frames: 0\n").find("vision.fixed_refit_frames: value 0 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_refit_frames: 2.5\n").find("vision.fixed_refit_frames: expected an integer"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_landmarks:\n    - {name: a, size_mm: 80, center_mm: [0, 0]}\n"
                     "    - {name: a, size_mm: 80, center_mm: [940, 0]}\n")
                .find("vision.fixed_landmarks: duplicate landmark name 'a'"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  fixed_landmarks:\n    - {name: effector, size_mm: 80, center_mm: [0, 0]}\n")
                .find("reserved"),
            std::string::npos);
  EXPECT_NE(error_of("vision:\n  sharpness: 3\n").find("vision.sharpness"), std::string::npos);
}

}  // namespace
}  // namespace cdpr
