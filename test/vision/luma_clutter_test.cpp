// A side whose luma transition is spoiled along most of its length (a dark block a px or two
// beyond it: red paper -> a thin light band -> dark, within the luma window) must take its line
// from excess red, not from the few luma profiles that pass the clean-transition tests. Random
// scene tilt seed 1006 (sim::random_scene, its own JPEG q95 4:2:0): luma keeps 11 of ~80
// profiles on the effector's top side and puts the side 0.28 px inward; weighted 8 : 1 over
// excess red, that moved the effector 0.26 mm, at 5.6 sigma.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "cdpr/io/jpeg_planes.hpp"
#include "cdpr/sim/random_scene.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::vision {
namespace {

TEST(LumaClutter, ASideWhoseLumaProfilesMostlyFailTakesItsExcessRedLine) {
  const sim::RandomScene scene = sim::random_scene(1006, sim::SceneCondition::tilt);
  ASSERT_TRUE(scene.intrinsics_known);
  sim::RenderScratch scratch;
  auto frame = sim::render_scene(scene.spec, scene.effector_mm, scratch);
  ASSERT_TRUE(frame) << frame.error().message;
  VisionConfig cfg;
  cfg.fixed_landmarks.clear();
  for (const auto& f : scene.spec.fixed_landmarks) cfg.fixed_landmarks.push_back({f.name, f.size_mm, f.center_mm});
  cfg.effector_size_mm = scene.spec.effector_size_mm;
  cfg.tracking = false;
  const auto& k = scene.spec.camera;
  CameraIntrinsics cam;
  cam.fx = k.fx_px, cam.fy = k.fy_px, cam.cx = k.cx_px, cam.cy = k.cy_px;
  for (std::size_t i = 0; i < 5; ++i) cam.dist[i] = k.distortion[i];
  cam.width = k.width_px, cam.height = k.height_px;
  auto det = LandmarkDetector::create(cfg, cam);
  ASSERT_TRUE(det) << det.error().message;
  auto jpeg = sim::encode_jpeg(frame->image, scene.jpeg);
  ASSERT_TRUE(jpeg) << jpeg.error().message;
  auto planes = io::decode_jpeg_planes(*jpeg);
  ASSERT_TRUE(planes);
  const DetectionResult& r = det->detect(planes->view());
  ASSERT_TRUE(r.ok) << r.error;
  const LandmarkResult* eff = nullptr;
  for (const auto& l : r.landmarks) {
    if (l.name == "effector") eff = &l;
  }
  ASSERT_NE(eff, nullptr);
  const sim::LandmarkTruth* truth = nullptr;
  for (const auto& t : frame->truth.landmarks) {
    if (t.name == "effector") truth = &t;
  }
  ASSERT_NE(truth, nullptr);
  double worst = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    worst = std::max(worst, std::hypot(eff->corners_px[i].x - truth->corners_px[i].x(), eff->corners_px[i].y - truth->corners_px[i].y()));
  }
  EXPECT_LT(worst, 0.2) << "effector corner px";
  const double ex = r.effector.position_mm.x - scene.effector_mm.x(), ey = r.effector.position_mm.y - scene.effector_mm.y();
  EXPECT_LT(std::hypot(ex, ey), 0.1) << "effector mm";
}

}  // namespace
}  // namespace cdpr::vision
