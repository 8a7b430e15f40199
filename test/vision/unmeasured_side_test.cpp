// A landmark side without a clean excess-red transition (material right beyond it) is measured
// on another signal or the landmark is reported as not found with its reason, never at a wrong
// position. Two random scenes (sim::random_scene) whose excess red cannot measure one side:
// surroundings seed 1005 (an orange strip 1.8 mm below a pulley: measured on the chroma nulling
// orange) and seed 1027 (pink and orange strips beside the effector: excess red and luma both
// take a strip's far edge on one side, 9 and 1.5 px out, which must be refused).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cdpr/io/jpeg_planes.hpp"
#include "cdpr/sim/random_scene.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::vision {
namespace {

struct Outcome {
  DetectionResult result;
  sim::SceneTruth truth;
};

Outcome detect_scene(std::uint64_t seed) {
  const sim::RandomScene scene = sim::random_scene(seed, sim::SceneCondition::surroundings);
  sim::RenderScratch scratch;
  auto frame = sim::render_scene(scene.spec, scene.effector_mm, scratch);
  EXPECT_TRUE(frame);
  VisionConfig cfg;
  cfg.fixed_landmarks.clear();
  for (const auto& f : scene.spec.fixed_landmarks) cfg.fixed_landmarks.push_back({f.name, f.size_mm, f.center_mm});
  cfg.effector_size_mm = scene.spec.effector_size_mm;
  cfg.tracking = false;
  auto det = LandmarkDetector::create(cfg, std::nullopt);
  EXPECT_TRUE(det);
  auto jpeg = sim::encode_jpeg(frame->image, scene.jpeg);
  EXPECT_TRUE(jpeg);
  auto planes = io::decode_jpeg_planes(*jpeg);
  EXPECT_TRUE(planes);
  return {det->detect(planes->view()), frame->truth};
}

// The largest corner distance from its truth over every landmark reported.
double worst_corner_px(const Outcome& o) {
  double worst = 0;
  for (const auto& l : o.result.landmarks) {
    for (const auto& t : o.truth.landmarks) {
      if (t.name != l.name) continue;
      for (std::size_t k = 0; k < 4; ++k) {
        worst = std::max(worst, std::hypot(l.corners_px[k].x - t.corners_px[k].x(), l.corners_px[k].y - t.corners_px[k].y()));
      }
    }
  }
  return worst;
}

TEST(UnmeasuredSide, ASideBesideOrangeMaterialIsMeasuredOnTheChromaThatNullsIt) {
  const Outcome o = detect_scene(1005);
  ASSERT_TRUE(o.result.ok) << o.result.error;
  EXPECT_EQ(o.result.landmarks.size(), o.truth.landmarks.size());
  EXPECT_LT(worst_corner_px(o), 0.3);
}

TEST(UnmeasuredSide, ASideOnAStripsFarEdgeIsRefusedNotReported) {
  const Outcome o = detect_scene(1027);
  // Whatever is reported lies at its landmark; the effector, whose side no signal measures at
  // its edge, is not reported, and the error says which side of which red square failed.
  EXPECT_LT(worst_corner_px(o), 0.6);
  EXPECT_FALSE(o.result.ok);
  EXPECT_NE(o.result.error.find("effector landmark not found"), std::string::npos) << o.result.error;
  EXPECT_NE(o.result.error.find("could not be measured"), std::string::npos) << o.result.error;
}

}  // namespace
}  // namespace cdpr::vision
