// The scene renderer: truth consistent with the camera model, landmarks drawn exactly where the
// truth says, determinism, 4:2:0 JPEG, and clear errors for bad input.
#include "cdpr/sim/scene.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/sim/scene_raster.hpp"

namespace cdpr::sim {
namespace {

SceneSpec quiet_spec() {
  SceneSpec s;
  s.read_noise_dn = 0;
  s.shot_noise_dn = 0;
  // Uniform surroundings for the landmarks, so each pixel's share of red can be read back.
  s.draw_cables = false;
  s.pulley_diameter_mm = 150;
  return s;
}

// World square outline, densely sampled (independent of the renderer's own subdivision).
std::vector<Eigen::Vector2d> dense_outline(const CameraModel& cam, const LandmarkTruth& t, int per_side) {
  const double h = 0.5 * t.size_mm;
  const std::array<Eigen::Vector3d, 4> c{t.center_mm + Eigen::Vector3d(-h, -h, 0), t.center_mm + Eigen::Vector3d(h, -h, 0),
                                         t.center_mm + Eigen::Vector3d(h, h, 0), t.center_mm + Eigen::Vector3d(-h, h, 0)};
  std::vector<Eigen::Vector2d> out;
  for (int s = 0; s < 4; ++s) {
    for (int k = 0; k < per_side; ++k) out.push_back(cam.project(c[s] + (c[(s + 1) % 4] - c[s]) * (double(k) / per_side)));
  }
  return out;
}

// Reads each pixel's share of landmark red back from the 8-bit image (least squares over the
// three channels against the known surrounding colour) and returns the area and centroid.
void measure_red(const Image& img, const LandmarkTruth& t, const Bgr& red, const Bgr& under, double& area,
                 Eigen::Vector2d& centroid) {
  double minx = 1e9, maxx = -1e9, miny = 1e9, maxy = -1e9;
  for (const auto& c : t.corners_px) {
    minx = std::min(minx, c.x()), maxx = std::max(maxx, c.x()), miny = std::min(miny, c.y()), maxy = std::max(maxy, c.y());
  }
  const Eigen::Vector3d r(red.b, red.g, red.r), u(under.b, under.g, under.r), d = r - u;
  area = 0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int y = int(miny) - 4; y <= int(maxy) + 4; ++y) {
    for (int x = int(minx) - 4; x <= int(maxx) + 4; ++x) {
      const std::uint8_t* p = &img.bgr[(std::size_t(y) * img.width + x) * 3];
      const Eigen::Vector3d v(p[0], p[1], p[2]);
      const double a = (v - u).dot(d) / d.squaredNorm();
      area += a;
      m += a * Eigen::Vector2d(x, y);
    }
  }
  centroid = m / area;
}

void expect_landmarks_drawn_at_truth(const SceneSpec& spec, const Eigen::Vector2d& eff) {
  auto frame = render_scene(spec, eff);
  ASSERT_TRUE(frame) << frame.error().message;
  auto cam = CameraModel::create(spec.camera, spec.placement);
  ASSERT_TRUE(cam);
  for (const auto& t : frame->truth.landmarks) {
    const Bgr under = t.name == "effector" ? spec.platform_colour : spec.pulley_colour;
    double area = 0;
    Eigen::Vector2d centroid;
    measure_red(frame->image, t, spec.landmark_colour, under, area, centroid);
    const auto outline = dense_outline(*cam, t, 400);
    const double true_area = std::abs(polygon_area(outline));
    // 8-bit quantisation of the edge pixels is the only loss: ~0.002 px^2 per edge pixel.
    // The only losses: 8-bit quantisation of the edge pixels (up to 0.5 DN, i.e. 0.0023 of a
    // pixel's share; coherent along an axis-aligned edge, so up to ~1 px^2 in all and ~0.001 px
    // of centroid) and the box filter's centroid bias (at most 1/(8 * side) px).
    EXPECT_NEAR(area, true_area, 1.2) << t.name;
    EXPECT_LT((centroid - polygon_centroid(outline)).norm(), 0.004) << t.name;
  }
}

TEST(Scene, TruthCornersAreProjectedWorldCornersInImageOrder) {
  SceneSpec s;
  s.placement.tilt_x_deg = 7.5;
  s.placement.tilt_y_deg = -6.5;
  s.placement.roll_deg = 2;
  s.camera.distortion = {-0.115, 0.062, 0.0007, -0.0004, -0.011};
  s.effector_plane_offset_mm = -25;
  s.fixed_landmarks.push_back({"pulley_lr", 80.0, {940, 900}});
  auto truth = scene_truth(s, {300, 600});
  ASSERT_TRUE(truth) << truth.error().message;
  ASSERT_EQ(truth->landmarks.size(), 4u);
  auto cam = CameraModel::create(s.camera, s.placement);
  ASSERT_TRUE(cam);
  const std::array<std::string, 4> names{"pulley_ul", "pulley_ur", "pulley_lr", "effector"};
  const std::array<Eigen::Vector3d, 4> centres{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(940, 0, 0),
                                               Eigen::Vector3d(940, 900, 0), Eigen::Vector3d(300, 600, -25)};
  for (int i = 0; i < 4; ++i) {
    const LandmarkTruth& t = truth->landmarks[i];
    EXPECT_EQ(t.name, names[i]);
    const double h = 0.5 * (i == 3 ? 111.0 : 80.0);
    EXPECT_EQ(t.size_mm, 2 * h);
    EXPECT_LT((t.center_px - cam->project(centres[i])).norm(), 1e-12);
    // TL, TR, BR, BL: the world's (-,-), (+,-), (+,+), (-,+) for this small roll.
    const std::array<Eigen::Vector3d, 4> w{centres[i] + Eigen::Vector3d(-h, -h, 0), centres[i] + Eigen::Vector3d(h, -h, 0),
                                           centres[i] + Eigen::Vector3d(h, h, 0), centres[i] + Eigen::Vector3d(-h, h, 0)};
    for (int k = 0; k < 4; ++k) EXPECT_LT((t.corners_px[k] - cam->project(w[k])).norm(), 1e-12) << t.name << k;
    EXPECT_LT(t.corners_px[0].x(), t.corners_px[1].x());
    EXPECT_LT(t.corners_px[0].y(), t.corners_px[3].y());
    EXPECT_GT(t.corners_px[2].x(), t.corners_px[3].x());
    EXPECT_GT(t.corners_px[2].y(), t.corners_px[1].y());
  }
}

TEST(Scene, CornerOrderFollowsTheImageUnderLargeRoll) {
  SceneSpec s;
  s.placement.roll_deg = 60;  // world TL is no longer the image's top-left
  s.placement.distance_mm = 2600;
  auto truth = scene_truth(s, {470, 450});
  ASSERT_TRUE(truth) << truth.error().message;
  for (const auto& t : truth->landmarks) {
    const auto& c = t.corners_px;
    const Eigen::Vector2d d0 = c[0] - t.center_px;
    EXPECT_LT(d0.x() + d0.y(), 0) << "TL is up-left of the centre";
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d a = c[k] - t.center_px, b = c[(k + 1) % 4] - t.center_px;
      EXPECT_GT(a.x() * b.y() - a.y() * b.x(), 0) << "clockwise on screen";
    }
  }
}

TEST(Scene, FrontoParallelLandmarksAreDrawnWhereTheTruthSays) {
  expect_landmarks_drawn_at_truth(quiet_spec(), {612.37, 388.91});
}

TEST(Scene, TiltedLandmarksAreDrawnWhereTheTruthSays) {
  SceneSpec s = quiet_spec();
  s.placement.tilt_x_deg = 7.5;
  s.placement.tilt_y_deg = -6.5;
  s.placement.roll_deg = 1.0;
  s.fixed_landmarks.push_back({"pulley_lr", 80.0, {940, 900}});
  s.fixed_landmarks.push_back({"pulley_ll", 80.0, {0, 900}});
  expect_landmarks_drawn_at_truth(s, {288.1, 702.6});
}

TEST(Scene, DistortedLandmarksAreDrawnWhereTheTruthSays) {
  SceneSpec s = quiet_spec();
  s.camera.distortion = {-0.115, 0.062, 0.0007, -0.0004, -0.011};
  s.camera.cx_px = 963.8;
  expect_landmarks_drawn_at_truth(s, {700.2, 650.4});
}

TEST(Scene, ParallaxLandmarkIsDrawnInItsOwnPlane) {
  SceneSpec s = quiet_spec();
  s.effector_plane_offset_mm = -25;
  expect_landmarks_drawn_at_truth(s, {200.5, 222.2});
  expect_landmarks_drawn_at_truth(s, {612.37, 388.91});
  auto t = scene_truth(s, {200.5, 222.2});
  ASSERT_TRUE(t);
  const LandmarkTruth& e = t->landmarks.back();
  // Nearer the camera: 111 mm looks 1450/1425 times larger, and the centre moves away from the
  // principal point by the same factor.
  EXPECT_NEAR((e.corners_px[1] - e.corners_px[0]).norm(), 111.0 * 1450.0 / 1425.0, 1e-9);
  EXPECT_NEAR(e.center_px.x(), 959.5 + (200.5 - 470.0) * 1450.0 / 1425.0, 1e-9);
}

TEST(Scene, SameSeedSameBytesOtherSeedOtherBytes) {
  SceneSpec s;
  s.read_noise_dn = 2;
  s.shot_noise_dn = 0.2;
  s.defocus_sigma_px = 0.8;
  s.motion_blur_px = 2.5;
  s.motion_blur_angle_deg = 30;
  s.vignetting = 0.1;
  s.light_gradient = 0.2;
  s.distractors = {2, 2, 5, true, 4.0};
  auto a = render_scene(s, {400, 500});
  auto b = render_scene(s, {400, 500});
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(a->image.bgr == b->image.bgr);
  ASSERT_EQ(a->truth.distractors.size(), b->truth.distractors.size());
  EXPECT_EQ(a->truth.distractors.size(), 9u);
  s.seed = 2;
  auto c = render_scene(s, {400, 500});
  ASSERT_TRUE(c);
  EXPECT_FALSE(a->image.bgr == c->image.bgr);
  EXPECT_NE(a->truth.distractors[0].center_px, c->truth.distractors[0].center_px);
}

TEST(Scene, DistractorsStayClearOfTheLandmarks) {
  SceneSpec s;
  s.distractors = {3, 3, 12, false, 4.0};
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    s.seed = seed;
    auto t = scene_truth(s, {470, 450});
    ASSERT_TRUE(t);
    EXPECT_EQ(t->distractors.size(), 18u);
    for (const auto& d : t->distractors) {
      for (const auto& l : t->landmarks) EXPECT_GT((d.center_px - l.center_px).norm(), 0.75 * l.size_mm) << d.kind;
    }
  }
}

TEST(Scene, JpegIs420AtTheRequestedQuality) {
  auto f = render_scene(SceneSpec{}, {470, 450});
  ASSERT_TRUE(f);
  auto q85 = encode_jpeg(f->image, 85);
  auto q70 = encode_jpeg(f->image, 70);
  ASSERT_TRUE(q85 && q70);
  EXPECT_LT(q70->size(), q85->size());
  // SOF0/SOF2 (baseline/progressive) frame header: per component id, sampling (h<<4|v), table.
  const auto& j = *q85;
  std::size_t sof = 0;
  for (std::size_t i = 2; i + 1 < j.size(); ++i) {
    if (j[i] == 0xFF && (j[i + 1] == 0xC0 || j[i + 1] == 0xC1 || j[i + 1] == 0xC2)) {
      sof = i;
      break;
    }
  }
  ASSERT_GT(sof, 0u);
  ASSERT_EQ(j[sof + 9], 3) << "three components";
  EXPECT_EQ(j[sof + 11], 0x22) << "luma 2x2";
  EXPECT_EQ(j[sof + 14], 0x11) << "Cb 1x1";
  EXPECT_EQ(j[sof + 17], 0x11) << "Cr 1x1";
  const cv::Mat dec = cv::imdecode(j, cv::IMREAD_COLOR);
  ASSERT_EQ(dec.cols, 1920);
  ASSERT_EQ(dec.rows, 1080);
  const cv::Mat orig(1080, 1920, CV_8UC3, f->image.bgr.data());
  EXPECT_GT(cv::PSNR(orig, dec), 35.0);
  auto png = encode_png(f->image);
  ASSERT_TRUE(png);
  EXPECT_EQ(cv::norm(orig, cv::imdecode(*png, cv::IMREAD_COLOR), cv::NORM_INF), 0.0);
}

TEST(Scene, BadInputGivesClearErrors) {
  SceneSpec s;
  auto far = render_scene(s, {5000, 0});
  ASSERT_FALSE(far);
  EXPECT_NE(far.error().message.find("outside the image"), std::string::npos) << far.error().message;
  EXPECT_FALSE(render_scene(s, {std::nan(""), 0}));
  s.camera.fx_px = -1;
  EXPECT_FALSE(render_scene(s, {470, 450}));
  s = {};
  s.effector_size_mm = 0;
  EXPECT_FALSE(scene_truth(s, {470, 450}));
  s = {};
  s.effector_plane_offset_mm = -1500;  // at the camera
  EXPECT_FALSE(scene_truth(s, {470, 450}));
  Image empty;
  EXPECT_FALSE(encode_jpeg(empty, 85));
  Image wrong{4, 4, std::vector<std::uint8_t>(10)};
  EXPECT_FALSE(encode_png(wrong));
  Image ok{4, 4, std::vector<std::uint8_t>(48)};
  EXPECT_FALSE(encode_jpeg(ok, 0));
  EXPECT_FALSE(encode_jpeg(ok, 101));
  EXPECT_TRUE(encode_jpeg(ok, 85));
}

}  // namespace
}  // namespace cdpr::sim
