// The detector on frames drawn by test/vision/synth_support.cpp (exact coverage, known
// corners): sub-pixel accuracy on both entry points, classification, distractors, cables,
// tracking and its fallback.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "cdpr/vision/detector.hpp"
#include "synth.hpp"

namespace cdpr::vision {
namespace {

using test::Quad;

const cv::Scalar kRed{42, 38, 196};

struct Scene {
  Quad ul, ur, eff;
  Point2 eff_mm;
  cv::Mat bgr;
};

// Scale exactly 1.05 px/mm, the upper-left pulley at (260.3, 170.7) px, a small roll.
Scene make_scene(Point2 eff_mm, double roll_rad, double blur, double noise, std::uint64_t seed,
                 bool distractors = false, bool cables = false) {
  const double s = 1.05;
  const Point2 o{260.3, 170.7};
  auto to_px = [&](Point2 w) {
    return Point2{o.x + s * (std::cos(roll_rad) * w.x - std::sin(roll_rad) * w.y),
                  o.y + s * (std::sin(roll_rad) * w.x + std::cos(roll_rad) * w.y)};
  };
  Scene sc;
  sc.eff_mm = eff_mm;
  sc.ul = test::square(to_px({0, 0}), 80 * s, roll_rad);
  sc.ur = test::square(to_px({940, 0}), 80 * s, roll_rad);
  sc.eff = test::square(to_px(eff_mm), 111 * s, roll_rad);
  cv::Mat img = test::background(1920, 1080);
  test::paint_quad(img, sc.ul, kRed);
  test::paint_quad(img, sc.ur, kRed);
  test::paint_quad(img, sc.eff, kRed);
  if (distractors) {
    test::paint_disk(img, {900, 300}, 45, kRed);                       // red disk
    test::paint_quad(img, {Point2{1300, 700}, {1460, 700}, {1460, 770}, {1300, 770}}, kRed);  // rectangle
    test::paint_disk(img, {400, 900}, 2.5, kRed);                      // specks
    test::paint_disk(img, {1700, 200}, 3, kRed);
  }
  if (cables) {
    // Dark cables, 4 px wide, across every landmark.
    for (const Quad* q : {&sc.ul, &sc.ur, &sc.eff}) {
      const Point2 a = (*q)[0], c = (*q)[2];
      test::paint_line(img, {a.x - 30, a.y + 10}, {c.x + 30, c.y - 25}, 4.0, {30, 30, 32});
    }
  }
  sc.bgr = test::finish(img, blur, noise, seed);
  return sc;
}

double corner_rms(const DetectionResult& r, const Scene& sc) {
  const Quad* truth[3] = {&sc.ul, &sc.ur, &sc.eff};
  double s2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < 3 && i < r.landmarks.size(); ++i) {
    for (std::size_t k = 0; k < 4; ++k) {
      const double dx = r.landmarks[i].corners_px[k].x - (*truth[i])[k].x;
      const double dy = r.landmarks[i].corners_px[k].y - (*truth[i])[k].y;
      s2 += dx * dx + dy * dy;
      ++n;
    }
  }
  return std::sqrt(s2 / std::max(n, 1));
}

VisionConfig config(const std::string& mode = "similarity") {
  VisionConfig c;
  c.measurement = mode;
  return c;
}

TEST(DetectorSynthetic, BgrCleanIsSubPixel) {
  auto det = LandmarkDetector::create(config());
  ASSERT_TRUE(det) << det.error().message;
  const Scene sc = make_scene({412.3, 518.9}, 0.02, 0.8, 0, 1);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.landmarks.size(), 3u);
  EXPECT_EQ(r.landmarks[0].name, "pulley_ul");
  EXPECT_EQ(r.landmarks[1].name, "pulley_ur");
  EXPECT_EQ(r.landmarks[2].name, "effector");
  EXPECT_EQ(r.mode, "similarity");
  EXPECT_LT(corner_rms(r, sc), 0.03);
  EXPECT_NEAR(r.effector.position_mm.x, 412.3, 0.03);
  EXPECT_NEAR(r.effector.position_mm.y, 518.9, 0.03);
  EXPECT_NEAR(r.scale_px_per_mm, 1.05, 1e-4);
  EXPECT_NEAR(r.landmarks[2].measured_size_mm, 111.0, 0.05);
  EXPECT_GT(r.effector.sigma_mm.x, 0.0);
  EXPECT_LT(r.effector.sigma_mm.x, 0.2);
}

// Profiles run along pixel columns or rows for sides within 30 degrees of an axis, stretched by
// 1 / cos of the side's angle: a camera turned by 11 and 20 degrees must measure as well on both
// entry points. (Frames turned by about 30 degrees or more lose pulley_ul in the full-frame
// search, with or without the column profiles: a limit of the blob stage, not tested here.)
TEST(DetectorSynthetic, TurnedLandmarksOnColumnProfiles) {
  for (const double roll : {0.2, 0.35}) {
    SCOPED_TRACE(roll);
    auto det = LandmarkDetector::create(config());
    ASSERT_TRUE(det);
    const Scene sc = make_scene({412.3, 300.9}, roll, 0.8, 1.0, 7);
    const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
    ASSERT_TRUE(r.ok) << r.error;
    const double rms_bgr = corner_rms(r, sc);
    EXPECT_LT(rms_bgr, 0.05);
    EXPECT_NEAR(r.effector.position_mm.x, 412.3, 0.05);
    EXPECT_NEAR(r.effector.position_mm.y, 300.9, 0.05);
    det->reset_tracking();  // (r is reused by the next call)
    const test::Planes p = test::to_ycbcr420(sc.bgr);
    const DetectionResult& y = det->detect(p.view());
    ASSERT_TRUE(y.ok) << y.error;
    EXPECT_LT(corner_rms(y, sc), 0.08);
    EXPECT_NEAR(y.effector.position_mm.x, 412.3, 0.08);
    EXPECT_NEAR(y.effector.position_mm.y, 300.9, 0.08);
    std::printf("[ turned ] roll %+.2f rad: corner RMS %.4f px (BGR) %.4f px (YCbCr)\n", roll, rms_bgr,
                corner_rms(y, sc));
  }
}

TEST(DetectorSynthetic, YCbCrPathMatchesTruth) {
  auto det = LandmarkDetector::create(config());
  ASSERT_TRUE(det);
  const Scene sc = make_scene({655.0, 301.7}, -0.03, 0.8, 1.5, 2);
  const test::Planes p = test::to_ycbcr420(sc.bgr);
  const DetectionResult& r = det->detect(p.view());
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_LT(corner_rms(r, sc), 0.06);
  EXPECT_NEAR(r.effector.position_mm.x, 655.0, 0.06);
  EXPECT_NEAR(r.effector.position_mm.y, 301.7, 0.06);
}

TEST(DetectorSynthetic, NoisyBlurredStillAccurate) {
  auto det = LandmarkDetector::create(config());
  ASSERT_TRUE(det);
  const Scene sc = make_scene({120.0, 700.0}, 0.0, 1.6, 4.0, 3);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_LT(corner_rms(r, sc), 0.08);
  EXPECT_NEAR(r.effector.position_mm.x, 120.0, 0.1);
  EXPECT_NEAR(r.effector.position_mm.y, 700.0, 0.1);
}

TEST(DetectorSynthetic, DistractorsAndCablesAreHandled) {
  auto det = LandmarkDetector::create(config());
  ASSERT_TRUE(det);
  const Scene sc = make_scene({300.0, 450.0}, 0.01, 0.8, 1.0, 4, true, true);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.landmarks.size(), 3u);
  EXPECT_LT(corner_rms(r, sc), 0.08);
  EXPECT_NEAR(r.effector.position_mm.x, 300.0, 0.1);
  EXPECT_NEAR(r.effector.position_mm.y, 450.0, 0.1);
}

TEST(DetectorSynthetic, TrackingFollowsAndFallsBack) {
  auto det = LandmarkDetector::create(config());
  ASSERT_TRUE(det);
  Point2 p{400, 400};
  for (int i = 0; i < 4; ++i) {
    const Scene sc = make_scene(p, 0.0, 0.8, 1.0, 10 + static_cast<std::uint64_t>(i));
    const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.tracked, i > 0) << "frame " << i;
    EXPECT_NEAR(r.effector.position_mm.x, p.x, 0.05);
    EXPECT_NEAR(r.effector.position_mm.y, p.y, 0.05);
    p.x += 6;
    p.y -= 4;
  }
  // A jump far outside the tracking window: the full-frame fallback finds it.
  const Scene far = make_scene({800, 750}, 0.0, 0.8, 1.0, 20);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(far.bgr));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(r.tracked);
  EXPECT_NEAR(r.effector.position_mm.x, 800, 0.05);
}

TEST(DetectorSynthetic, ScaleModeIsTheStartingMethod) {
  auto det = LandmarkDetector::create(config("scale"));
  ASSERT_TRUE(det);
  const Scene sc = make_scene({412.3, 518.9}, 0.0, 0.8, 0, 1);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(sc.bgr));
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.mode, "scale");
  // Pixel contours of an eroded mask: the top edge comes out ~3 px short of 84 px, so the scale
  // is a few percent low and the offset from the upper-left landmark a few percent long.
  EXPECT_LT(r.scale_px_per_mm, 1.05);
  EXPECT_GT(r.scale_px_per_mm, 0.95);
  EXPECT_NEAR(r.effector.position_mm.x, 412.3 * 1.05 / r.scale_px_per_mm, 1.5);
  EXPECT_NEAR(r.effector.position_mm.y, 518.9 * 1.05 / r.scale_px_per_mm, 1.5);
  EXPECT_GT(std::abs(r.effector.position_mm.x - 412.3), 1.0);
}

}  // namespace
}  // namespace cdpr::vision
