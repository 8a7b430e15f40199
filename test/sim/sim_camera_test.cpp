// The fast simulated camera: its frames match render_scene() of the same pose (no noise in
// either), the effector landmark is drawn exactly where scene_truth() says, the noise changes
// from frame to frame, the JPEG is 4:2:0, and bad poses are errors.
#include "cdpr/sim/sim_camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/config/config.hpp"
#include "cdpr/sim/scene_frameset.hpp"
#include "cdpr/sim/scene_raster.hpp"

namespace cdpr::sim {
namespace {

SceneSpec quiet(const std::string& category) {
  auto s = category_spec(category, 0);
  EXPECT_TRUE(s) << s.error().message;
  s->read_noise_dn = 0;
  s->shot_noise_dn = 0;
  return *s;
}

struct Diff {
  double mean_all = 0;      ///< mean |a - b| over the whole image, DN
  double mean_effector = 0; ///< over the effector landmark's box plus 6 px
  int max_effector = 0;
};

Diff compare(const Image& a, const Image& b, const LandmarkTruth& eff) {
  Diff d;
  double sum = 0;
  for (std::size_t i = 0; i < a.bgr.size(); ++i) sum += std::abs(int(a.bgr[i]) - int(b.bgr[i]));
  d.mean_all = sum / double(a.bgr.size());
  double minx = 1e9, maxx = -1e9, miny = 1e9, maxy = -1e9;
  for (const auto& c : eff.corners_px) {
    minx = std::min(minx, c.x()), maxx = std::max(maxx, c.x()), miny = std::min(miny, c.y()), maxy = std::max(maxy, c.y());
  }
  double s = 0;
  int n = 0;
  for (int y = int(miny) - 6; y <= int(maxy) + 6; ++y) {
    for (int x = int(minx) - 6; x <= int(maxx) + 6; ++x) {
      for (int c = 0; c < 3; ++c) {
        const std::size_t i = (std::size_t(y) * a.width + x) * 3 + c;
        const int e = std::abs(int(a.bgr[i]) - int(b.bgr[i]));
        s += e;
        d.max_effector = std::max(d.max_effector, e);
        ++n;
      }
    }
  }
  d.mean_effector = s / n;
  return d;
}

const std::vector<Eigen::Vector2d> kPoses{{470, 450}, {230.7, 215.3}, {702.1, 688.9}, {655.5, 241.2}, {260.2, 701.4}};

class SimCameraMatchesRenderScene : public ::testing::TestWithParam<std::string> {};

TEST_P(SimCameraMatchesRenderScene, AtSeveralPoses) {
  const SceneSpec spec = quiet(GetParam());
  auto cam = SimCamera::create(spec);
  ASSERT_TRUE(cam) << cam.error().message;
  Diff worst;
  for (const auto& pose : kPoses) {
    auto ref = render_scene(spec, pose);
    ASSERT_TRUE(ref) << ref.error().message;
    ASSERT_TRUE((*cam)->render(pose));
    const Image& fast = (*cam)->image();
    ASSERT_EQ(fast.width, ref->image.width);
    ASSERT_EQ(fast.bgr.size(), ref->image.bgr.size());
    const Diff d = compare(fast, ref->image, ref->truth.landmarks.back());
    // Only the cables are drawn another way (analytic coverage of a straight strip), and the
    // optics' blur is summed in another order: a fraction of a DN over the whole frame.
    EXPECT_LT(d.mean_all, 0.02) << GetParam() << " at " << pose.transpose();
    // Around the effector the same passes run on the same values (blur order aside).
    EXPECT_LT(d.mean_effector, 0.01) << GetParam() << " at " << pose.transpose();
    EXPECT_LE(d.max_effector, 1) << GetParam() << " at " << pose.transpose();
    worst.mean_all = std::max(worst.mean_all, d.mean_all);
    worst.mean_effector = std::max(worst.mean_effector, d.mean_effector);
    worst.max_effector = std::max(worst.max_effector, d.max_effector);
  }
  // The measure sees a pose error: frames 0.3 mm apart differ far more than the two renderers.
  ASSERT_TRUE((*cam)->render(kPoses[0] + Eigen::Vector2d(0.3, 0.0)));
  auto ref0 = render_scene(spec, kPoses[0]);
  ASSERT_TRUE(ref0);
  const Diff off = compare((*cam)->image(), ref0->image, ref0->truth.landmarks.back());
  EXPECT_GT(off.mean_effector, 10 * std::max(worst.mean_effector, 0.01));
  std::printf("%s: |SimCamera - render_scene| mean %.4f DN (frame), %.4f DN (effector box), max %d DN (effector box)\n",
              GetParam().c_str(), worst.mean_all, worst.mean_effector, worst.max_effector);
}

INSTANTIATE_TEST_SUITE_P(Scenes, SimCameraMatchesRenderScene,
                         ::testing::Values("clean", "noisy", "distortion", "tilt", "dim", "parallax"));

TEST(SimCamera, EffectorDrawnExactlyWhereTheTruthSays) {
  SceneSpec spec = quiet("clean");
  auto cam = SimCamera::create(spec);
  ASSERT_TRUE(cam);
  const Bgr red = spec.landmark_colour, under = spec.platform_colour;
  const Eigen::Vector3d r(red.b, red.g, red.r), u(under.b, under.g, under.r), dr = r - u;
  for (const auto& pose : kPoses) {
    ASSERT_TRUE((*cam)->render(pose));
    auto truth = (*cam)->truth(pose);
    ASSERT_TRUE(truth);
    const LandmarkTruth& t = truth->landmarks.back();
    ASSERT_EQ(t.name, "effector");
    const Image& img = (*cam)->image();
    double minx = 1e9, maxx = -1e9, miny = 1e9, maxy = -1e9;
    for (const auto& c : t.corners_px) {
      minx = std::min(minx, c.x()), maxx = std::max(maxx, c.x()), miny = std::min(miny, c.y()), maxy = std::max(maxy, c.y());
    }
    double area = 0;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (int y = int(miny) - 4; y <= int(maxy) + 4; ++y) {
      for (int x = int(minx) - 4; x <= int(maxx) + 4; ++x) {
        const std::uint8_t* p = &img.bgr[(std::size_t(y) * img.width + x) * 3];
        const double a = (Eigen::Vector3d(p[0], p[1], p[2]) - u).dot(dr) / dr.squaredNorm();
        area += a;
        m += a * Eigen::Vector2d(x, y);
      }
    }
    const std::vector<Eigen::Vector2d> poly(t.corners_px.begin(), t.corners_px.end());
    EXPECT_NEAR(area, std::abs(polygon_area(poly)), 1.2) << pose.transpose();
    EXPECT_LT((m / area - polygon_centroid(poly)).norm(), 0.004) << pose.transpose();
  }
}

TEST(SimCamera, NoiseChangesFromFrameToFrame) {
  auto spec = category_spec("clean", 0);
  ASSERT_TRUE(spec);
  auto cam = SimCamera::create(*spec);
  ASSERT_TRUE(cam);
  const Eigen::Vector2d pose(470, 450);
  ASSERT_TRUE((*cam)->render(pose));
  const Image first = (*cam)->image();
  ASSERT_TRUE((*cam)->render(pose));
  const Image& second = (*cam)->image();
  auto truth = (*cam)->truth(pose);
  ASSERT_TRUE(truth);
  // Around every landmark the two frames differ like two independent noise draws, with no
  // offset between them.
  for (const auto& lm : truth->landmarks) {
    const Eigen::Vector2d c = lm.center_px;
    for (int ch = 0; ch < 3; ++ch) {
      double sum = 0, sum2 = 0, level = 0;
      int n = 0;
      for (int y = int(c.y()) - 30; y < int(c.y()) + 30; ++y) {
        for (int x = int(c.x()) - 30; x < int(c.x()) + 30; ++x) {
          const std::size_t i = (std::size_t(y) * first.width + x) * 3 + ch;
          const double d = double(first.bgr[i]) - double(second.bgr[i]);
          sum += d, sum2 += d * d, level += first.bgr[i], ++n;
        }
      }
      const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
      // Two independent draws of sigma^2 = read^2 + shot * value differ by sqrt(2) sigma.
      const double expected = std::sqrt(2.0 * (spec->read_noise_dn * spec->read_noise_dn + spec->shot_noise_dn * level / n));
      EXPECT_LT(std::abs(mean), 0.15) << lm.name << " channel " << ch;
      EXPECT_NEAR(sd, expected, 0.15 * expected) << lm.name << " channel " << ch;
    }
  }
  // The same seed gives the same sequence of frames.
  auto again = SimCamera::create(*spec);
  ASSERT_TRUE(again);
  ASSERT_TRUE((*again)->render(pose));
  EXPECT_EQ((*again)->image().bgr, first.bgr);
}

TEST(SimCamera, JpegIs420AndDecodesToTheFrame) {
  auto cam = SimCamera::create(quiet("clean"), SimCameraOptions{90, 1});
  ASSERT_TRUE(cam);
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE((*cam)->render_jpeg({400, 500}, jpeg));
  ASSERT_GT(jpeg.size(), 1000u);
  const auto capacity = jpeg.capacity();
  const auto* data = jpeg.data();
  for (int i = 1; i < 5; ++i) ASSERT_TRUE((*cam)->render_jpeg({400.0 + 7 * i, 500.0 - 5 * i}, jpeg));
  // Room to spare after the first frame: frames of the same kind do not reallocate.
  EXPECT_EQ(jpeg.capacity(), capacity);
  EXPECT_EQ(jpeg.data(), data);
  // SOF0: the luma component samples 2x2, chroma 1x1.
  bool found = false;
  for (std::size_t i = 0; i + 17 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC0) {
      EXPECT_EQ(jpeg[i + 9], 3);
      EXPECT_EQ(jpeg[i + 11], 0x22);
      EXPECT_EQ(jpeg[i + 14], 0x11);
      EXPECT_EQ(jpeg[i + 17], 0x11);
      found = true;
      break;
    }
  }
  EXPECT_TRUE(found);
  const cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.cols, 1920);
  ASSERT_EQ(decoded.rows, 1080);
  double sum = 0;
  const Image& img = (*cam)->image();
  for (std::size_t i = 0; i < img.bgr.size(); ++i) sum += std::abs(int(decoded.data[i]) - int(img.bgr[i]));
  EXPECT_LT(sum / double(img.bgr.size()), 2.0);
}

TEST(SimCamera, BadPosesAndOptionsAreErrors) {
  auto cam = SimCamera::create(quiet("clean"));
  ASSERT_TRUE(cam);
  std::vector<std::uint8_t> jpeg;
  auto nan = (*cam)->render_jpeg({std::nan(""), 1.0}, jpeg);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().message, "effector position must be finite");
  auto out = (*cam)->render_jpeg({5000, 450}, jpeg);
  ASSERT_FALSE(out);
  EXPECT_EQ(out.error().message, "landmark effector is outside the image");
  EXPECT_EQ((*cam)->frames(), 0u);
  EXPECT_FALSE(SimCamera::create(quiet("clean"), SimCameraOptions{0, 1}));
  EXPECT_FALSE(SimCamera::create(quiet("clean"), SimCameraOptions{101, 1}));
}

TEST(SimCamera, ConfigScenesAreTheFrameSetCategories) {
  const auto& scenes = sim_camera_scenes();
  ASSERT_EQ(scenes.size(), frame_set_categories().size());
  for (std::size_t i = 0; i < scenes.size(); ++i) EXPECT_EQ(scenes[i], frame_set_categories()[i]);
}

TEST(SimCamera, FromConfigUsesTheTrueAnchorsAndTheConfiguredLandmarks) {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.sim.camera.jpeg_quality = 77;
  auto cam = SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(cam) << cam.error().message;
  const SceneSpec& s = (*cam)->spec();
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(s.pulleys_mm[std::size_t(i)], cfg.robot.anchors_mm[std::size_t(i)] + cfg.sim.true_geometry.anchor_offsets_mm[std::size_t(i)]);
  }
  ASSERT_EQ(s.fixed_landmarks.size(), cfg.vision.fixed_landmarks.size());
  for (std::size_t i = 0; i < s.fixed_landmarks.size(); ++i) {
    EXPECT_EQ(s.fixed_landmarks[i].name, cfg.vision.fixed_landmarks[i].name);
    EXPECT_EQ(s.fixed_landmarks[i].center_mm, cfg.vision.fixed_landmarks[i].center_mm);
  }
  EXPECT_DOUBLE_EQ(s.effector_size_mm, cfg.vision.effector_size_mm);
  EXPECT_EQ((*cam)->options().jpeg_quality, 77);
  EXPECT_EQ(s.distractors.disks + s.distractors.rectangles + s.distractors.specks, 0);
}

}  // namespace
}  // namespace cdpr::sim
