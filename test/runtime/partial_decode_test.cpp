// Tracking on partially decoded frames measures what tracking on whole decodes measures: two
// vision stages, one decoding only the tracking windows (capture.decode_windows) and one
// decoding every frame whole, see the same JPEG frames of a moving effector (the simulator's
// scenes, a jump that loses tracking included) and report the same corners within 0.01 px. The
// partial stage's buffers are filled with junk before every frame, so a read outside what was
// decoded shows.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "cdpr/config/config.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/runtime/vision_stage.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::runtime {
namespace {

struct Rig {
  explicit Rig(const Config& cfg, bool windows)
      : pipe(std::move(*io::FramePool::create(4, 1920, 1080)), 0.002),
        det(std::move(*vision::LandmarkDetector::create(cfg.vision))),
        stage(det, pipe, windows) {}
  /// One frame through the vision stage; false if it gave no landmarks sample.
  bool measure(const std::vector<std::uint8_t>& jpeg, std::uint8_t junk, LandmarksSample& out) {
    const auto h = pipe.pool->acquire();
    if (!h) return false;
    io::FrameBuffer& b = pipe.pool->buffer(*h);
    const std::size_t n = static_cast<std::size_t>(b.y_stride()) * static_cast<std::size_t>(b.rows());
    std::memset(b.y_data(), junk, n);
    std::memset(b.cb_data(), junk, n);
    std::memset(b.cr_data(), junk, n);
    b.jpeg = jpeg;
    b.capture_ns = 1;
    if (pipe.frames.push_drop_oldest(*h)) return false;
    return stage.step() && pipe.landmarks.try_pop(out);
  }
  Pipeline pipe;
  vision::LandmarkDetector det;
  VisionStage stage;
};

TEST(PartialDecode, TrackingOnWindowsGivesTheWholeDecodesPositions) {
  for (const char* scene : {"clean", "dim", "noisy"}) {
    Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
    cfg.sim.camera.scene = scene;
    auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
    ASSERT_TRUE(cam) << cam.error().message;
    Rig part(cfg, true), whole(cfg, false);
    std::vector<std::uint8_t> jpeg;
    double worst = 0;
    int tracked = 0;
    for (int i = 0; i < 40; ++i) {
      // 100 mm/s at 30 fps along a slow curve, and one jump of 150 mm: tracking is lost there.
      const double t = i / 30.0;
      Eigen::Vector2d pose(400 + 100 * t + (i >= 25 ? 150 : 0), 420 + 30 * std::sin(3 * t));
      ASSERT_TRUE((*cam)->render_jpeg(pose, jpeg)) << scene;
      LandmarksSample a, b;
      ASSERT_TRUE(part.measure(jpeg, static_cast<std::uint8_t>(i * 37 + 11), a)) << scene << " frame " << i;
      ASSERT_TRUE(whole.measure(jpeg, 0, b)) << scene << " frame " << i;
      ASSERT_EQ(std::string(a.mode.data()), std::string(b.mode.data())) << scene << " frame " << i;
      ASSERT_EQ(a.count, b.count) << scene << " frame " << i;
      ASSERT_EQ(a.effector_valid, b.effector_valid);
      if (std::string(a.mode.data()) == "track") ++tracked;
      for (int l = 0; l < a.count; ++l) {
        for (std::size_t k = 0; k < 4; ++k) {
          const auto& p = a.landmarks[static_cast<std::size_t>(l)].corners_px[k];
          const auto& q = b.landmarks[static_cast<std::size_t>(l)].corners_px[k];
          worst = std::max(worst, std::hypot(p[0] - q[0], p[1] - q[1]));
        }
      }
    }
    EXPECT_LE(worst, 0.01) << scene;
    EXPECT_GE(tracked, 35) << scene;  // all but the first frame and the one after the jump
    EXPECT_GE(part.pipe.frames_partial.load(), 35u) << scene;
    EXPECT_EQ(whole.pipe.frames_partial.load(), 0u) << scene;
    std::printf("%s: %d of 40 frames tracked on partial decodes, worst corner difference %.2g px\n", scene, tracked, worst);
  }
}

}  // namespace
}  // namespace cdpr::runtime
