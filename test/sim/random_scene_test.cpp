// The random scene generator: every condition gives renderable scenes with the landmarks in the
// image and not covered, its own trouble, the same bytes for the same seed and others for
// another seed; and what it costs to render.
#include "cdpr/sim/random_scene.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace cdpr::sim {
namespace {

bool same_spec_values(const RandomScene& a, const RandomScene& b) {
  return a.effector_mm == b.effector_mm && a.spec.seed == b.spec.seed && a.spec.side_strips.size() == b.spec.side_strips.size() &&
         a.spec.placement.tilt_x_deg == b.spec.placement.tilt_x_deg && a.jpeg.quality == b.jpeg.quality;
}

// Inside a landmark, 4 px in from its corners, the paper is red: no surrounding covers it.
void expect_paper_visible(const Image& img, const LandmarkTruth& t) {
  int red = 0, total = 0;
  for (double s = 0.1; s <= 0.9; s += 0.1) {
    for (double r = 0.1; r <= 0.9; r += 0.1) {
      const Eigen::Vector2d top = t.corners_px[0] + s * (t.corners_px[1] - t.corners_px[0]);
      const Eigen::Vector2d bottom = t.corners_px[3] + s * (t.corners_px[2] - t.corners_px[3]);
      const Eigen::Vector2d p = top + r * (bottom - top);
      const std::uint8_t* q = &img.bgr[(std::size_t(std::lround(p.y())) * img.width + std::size_t(std::lround(p.x()))) * 3];
      red += q[2] > 1.6 * std::max(q[0], q[1]) ? 1 : 0;
      ++total;
    }
  }
  EXPECT_EQ(red, total) << t.name;
}

TEST(RandomScene, NamesRoundTrip) {
  for (SceneCondition c : scene_conditions()) EXPECT_EQ(condition_from_name(condition_name(c)), c);
  EXPECT_EQ(condition_name(SceneCondition::noisy_blur), "noisy_blur");
  EXPECT_FALSE(condition_from_name("foggy"));
}

TEST(RandomScene, EveryConditionRendersSaneDeterministicScenes) {
  for (SceneCondition c : scene_conditions()) {
    const std::string name(condition_name(c));
    for (std::uint64_t seed : {1u, 2u}) {
      const RandomScene r = random_scene(seed, c);
      EXPECT_EQ(r.condition, c);
      EXPECT_TRUE(same_spec_values(r, random_scene(seed, c))) << name;
      EXPECT_GE(r.effector_mm.x(), 150.0);
      EXPECT_LE(r.effector_mm.x(), 790.0);
      EXPECT_GE(r.effector_mm.y(), 150.0);
      EXPECT_LE(r.effector_mm.y(), 750.0);
      EXPECT_LE(std::abs(r.spec.effector_rotation_deg), 5.0);
      EXPECT_GE(r.jpeg.quality, 70);
      EXPECT_LE(r.jpeg.quality, 95);
      EXPECT_EQ(r.intrinsics_known, c == SceneCondition::distortion || c == SceneCondition::tilt ||
                                        c == SceneCondition::plane_offset);
      auto a = render_scene(r.spec, r.effector_mm);
      auto b = render_scene(r.spec, r.effector_mm);
      ASSERT_TRUE(a && b) << name << ": " << (a ? b.error().message : a.error().message);
      EXPECT_TRUE(a->image.bgr == b->image.bgr) << name << " seed " << seed;
      for (const auto& t : a->truth.landmarks) {
        for (const auto& p : t.corners_px) {
          EXPECT_TRUE(p.x() >= 10 && p.y() >= 10 && p.x() <= 1909 && p.y() <= 1069) << name << " " << t.name;
        }
        if (c != SceneCondition::distractors) expect_paper_visible(a->image, t);
      }
      auto jpeg = encode_jpeg(a->image, r.jpeg);
      ASSERT_TRUE(jpeg) << name << ": " << jpeg.error().message;
      EXPECT_EQ(cv::imdecode(*jpeg, cv::IMREAD_COLOR).cols, 1920);
      if (seed == 2) {
        const RandomScene other = random_scene(1, c);
        auto o = render_scene(other.spec, other.effector_mm);
        ASSERT_TRUE(o);
        EXPECT_FALSE(o->image.bgr == a->image.bgr) << name;
        EXPECT_NE(other.effector_mm, r.effector_mm) << name;
      }
    }
  }
}

TEST(RandomScene, ManySeedsGiveValidScenesQuickly) {
  // The generator redraws a scene whose landmarks miss the image; over many seeds every scene
  // it returns is valid, with every corner well inside and the workspace's range of poses.
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (SceneCondition c : scene_conditions()) {
    for (std::uint64_t seed = 100; seed < 400; ++seed) {
      const RandomScene r = random_scene(seed, c);
      auto t = scene_truth(r.spec, r.effector_mm);
      ASSERT_TRUE(t) << condition_name(c) << " seed " << seed << ": " << t.error().message;
      for (const auto& l : t->landmarks) {
        for (const auto& p : l.corners_px) ASSERT_TRUE(p.x() >= 12 && p.y() >= 12 && p.x() <= 1907 && p.y() <= 1067);
      }
      lo = lo.cwiseMin(r.effector_mm);
      hi = hi.cwiseMax(r.effector_mm);
    }
  }
  EXPECT_LT(lo.x(), 160.0);
  EXPECT_GT(hi.x(), 780.0);
  EXPECT_LT(lo.y(), 160.0);
  EXPECT_GT(hi.y(), 740.0);
}

TEST(RandomScene, ConditionsCarryTheirTrouble) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto tilt = random_scene(seed, SceneCondition::tilt).spec.placement;
    const double total = std::hypot(tilt.tilt_x_deg, tilt.tilt_y_deg);
    EXPECT_GE(total, 5.0);
    EXPECT_LE(total, 15.0);
    const auto off = random_scene(seed, SceneCondition::plane_offset).spec.effector_plane_offset_mm;
    EXPECT_TRUE(off <= -20.0 && off >= -60.0) << off;
    const auto k = random_scene(seed, SceneCondition::distortion).spec.camera.distortion;
    EXPECT_LE(std::abs(k[0]), 0.1);
    const auto& hard = random_scene(seed, SceneCondition::surroundings).spec;
    for (const auto& d : hard.pulley_diameters_mm) EXPECT_LT(*d, 113.0) << "smaller than the 80 mm landmark's diagonal";
    for (const auto& s : hard.side_strips) EXPECT_LE(s.gap_mm, 3.0);
    EXPECT_GE(hard.side_strips.size(), 6u);
    const auto noisy = random_scene(seed, SceneCondition::noisy_blur).spec;
    EXPECT_GE(noisy.read_noise_dn, 3.0);
    EXPECT_GE(noisy.defocus_sigma_px, 1.0);
    EXPECT_TRUE(random_scene(seed, SceneCondition::distractors).spec.distractors.crossing_cables);
    EXPECT_LE(random_scene(seed, SceneCondition::dim_gradient).spec.light_gain, 0.7);
  }
}

TEST(RandomScene, ReusedMemoryDrawsTheSameBytes) {
  RenderScratch scratch;
  for (SceneCondition c : {SceneCondition::noisy_blur, SceneCondition::surroundings, SceneCondition::tilt}) {
    const RandomScene r = random_scene(3, c);
    auto fresh = render_scene(r.spec, r.effector_mm);
    auto reused = render_scene(r.spec, r.effector_mm, scratch);
    ASSERT_TRUE(fresh && reused);
    EXPECT_TRUE(fresh->image.bgr == reused->image.bgr) << condition_name(c);
  }
}

}  // namespace
}  // namespace cdpr::sim
