// The detector on uncompressed renders of every frame-set category (cdpr::sim scene renderer,
// exact truth): corner RMS at most 0.05 px (issue 3) and the effector within the category's
// bound, in the mode each category's config resolves to.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "cdpr/calib/camera_file.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/scene_frameset.hpp"
#include "cdpr/vision/detector.hpp"
#include "synth.hpp"

namespace cdpr::vision {
namespace {

struct Case {
  const char* category;
  const char* mode;
  double max_effector_mm;
  double max_corner_rms_px = 0.05;  ///< issue 3: 0.05 px on uncompressed renders
};

class RenderedCategory : public ::testing::TestWithParam<Case> {};

TEST_P(RenderedCategory, SubPixelCornersAndMillimetres) {
  const Case c = GetParam();
  const std::string dir = ::testing::TempDir() + "render_" + c.category;
  std::filesystem::create_directories(dir);
  // Two effector positions per category, far apart in the workspace.
  const Eigen::Vector2d poses[2] = {{233.0, 301.0}, {688.0, 702.0}};
  for (int i = 0; i < 2; ++i) {
    auto spec = sim::category_spec(c.category, i);
    ASSERT_TRUE(spec) << spec.error().message;
    const std::string cam_file = sim::category_intrinsics_file(c.category);
    if (!cam_file.empty()) {
      ASSERT_TRUE(sim::write_intrinsics_yaml(dir + "/" + cam_file, spec->camera));
    }
    const Config cfg = parse_config(sim::category_config_yaml(c.category, *spec), std::string(c.category) + ".yaml", dir);
    std::optional<CameraIntrinsics> cam;
    if (!cfg.camera.intrinsics_file.empty()) {
      auto k = calib::load_camera_intrinsics(cfg.camera.intrinsics_file);
      ASSERT_TRUE(k) << k.error().message;
      cam = *k;
    }
    auto det = LandmarkDetector::create(cfg.vision, cam);
    ASSERT_TRUE(det) << det.error().message;
    EXPECT_EQ(det->mode(), c.mode);
    auto frame = sim::render_scene(*spec, poses[i]);
    ASSERT_TRUE(frame) << frame.error().message;
    const sim::Image& im = frame->image;
    const BgrView v{im.bgr.data(), im.width, im.height, 3 * static_cast<std::ptrdiff_t>(im.width), 3};
    const DetectionResult& r = det->detect_bgr(v);
    ASSERT_TRUE(r.ok) << c.category << " " << i << ": " << r.error;
    ASSERT_EQ(r.landmarks.size(), frame->truth.landmarks.size());
    double s2 = 0;
    int n = 0;
    for (const auto& t : frame->truth.landmarks) {
      const LandmarkResult* hit = nullptr;
      for (const auto& l : r.landmarks) {
        if (l.name == t.name) hit = &l;
      }
      ASSERT_NE(hit, nullptr) << t.name;
      for (std::size_t k = 0; k < 4; ++k) {
        s2 += std::pow(hit->corners_px[k].x - t.corners_px[k].x(), 2) + std::pow(hit->corners_px[k].y - t.corners_px[k].y(), 2);
        ++n;
      }
      EXPECT_NEAR(hit->center_px.x, t.center_px.x(), 2 * c.max_corner_rms_px) << t.name;
      EXPECT_NEAR(hit->center_px.y, t.center_px.y(), 2 * c.max_corner_rms_px) << t.name;
    }
    const double rms = std::sqrt(s2 / n);
    EXPECT_LE(rms, c.max_corner_rms_px) << c.category << " frame " << i;
    const double err = std::hypot(r.effector.position_mm.x - poses[i].x(), r.effector.position_mm.y - poses[i].y());
    EXPECT_LE(err, c.max_effector_mm) << c.category << " frame " << i;
    std::printf("[ render ] %-12s frame %d: corner RMS %.4f px, effector error %.4f mm, sigma (%.3f, %.3f) mm\n",
                c.category, i, rms, err, r.effector.sigma_mm.x, r.effector.sigma_mm.y);
  }
}

INSTANTIATE_TEST_SUITE_P(Categories, RenderedCategory,
                         ::testing::Values(Case{"clean", "similarity", 0.08}, Case{"noisy", "similarity", 0.15},
                                           Case{"distortion", "pose", 0.15}, Case{"tilt", "homography", 0.15},
                                           Case{"distractors", "similarity", 0.15}, Case{"dim", "similarity", 0.15},
                                           Case{"parallax", "pose", 0.15}),
                         [](const ::testing::TestParamInfo<Case>& p) { return std::string(p.param.category); });

}  // namespace
}  // namespace cdpr::vision
