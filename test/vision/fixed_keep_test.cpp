// Tracking keeps the fixed landmarks' last full fit and only checks it per frame (detector.cpp):
// these tests hold that to the behaviour of refitting every frame. A camera that moves is noticed
// and refitted within the frame; sequences of recorded frames stay within issue 3's bounds; a
// still camera with fresh sensor noise per frame keeps its fit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cdpr/calib/camera_file.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/io/jpeg_planes.hpp"
#include "cdpr/vision/detector.hpp"
#include "synth.hpp"

namespace cdpr::vision {
namespace {

const std::string kFrames = std::string(CDPR_SOURCE_DIR) + "/data/frames";

LandmarkDetector make_detector(const std::string& config_name) {
  const Config cfg = load_config(kFrames + "/" + config_name);
  std::optional<CameraIntrinsics> cam;
  if (!cfg.camera.intrinsics_file.empty()) {
    auto c = calib::load_camera_intrinsics(cfg.camera.intrinsics_file);
    if (!c) throw std::runtime_error(c.error().message);
    cam = *c;
  }
  VisionConfig v = cfg.vision;
  v.tracking = true;
  auto d = LandmarkDetector::create(v, cam);
  if (!d) throw std::runtime_error(d.error().message);
  return std::move(*d);
}

io::JpegPlanes load_planes(const std::string& image) {
  auto p = io::read_jpeg_planes(kFrames + "/" + image);
  if (!p) throw std::runtime_error(p.error().message);
  return std::move(*p);
}

// The frame moved by (dx, dy) luma px (even, so 4:2:0 chroma moves by whole samples): the image
// a camera sees after a bump, edge pixels repeated.
io::JpegPlanes shifted(const io::JpegPlanes& in, int dx, int dy) {
  io::JpegPlanes out = in;
  auto move = [](const std::vector<std::uint8_t>& src, std::vector<std::uint8_t>& dst, int w, int h, int sx, int sy) {
    for (int y = 0; y < h; ++y) {
      const int ys = std::clamp(y - sy, 0, h - 1);
      for (int x = 0; x < w; ++x) {
        const int xs = std::clamp(x - sx, 0, w - 1);
        dst[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
            src[static_cast<std::size_t>(ys) * static_cast<std::size_t>(w) + static_cast<std::size_t>(xs)];
      }
    }
  };
  move(in.y, out.y, in.width, in.height, dx, dy);
  move(in.cb, out.cb, in.chroma_width, in.chroma_height, dx / 2, dy / 2);
  move(in.cr, out.cr, in.chroma_width, in.chroma_height, dx / 2, dy / 2);
  return out;
}

double max_corner_diff(const DetectionResult& a, const DetectionResult& b, Point2 shift_b_to_a = {0, 0},
                       bool fixed_only = false) {
  double m = 0;
  EXPECT_EQ(a.landmarks.size(), b.landmarks.size());
  for (std::size_t i = 0; i < std::min(a.landmarks.size(), b.landmarks.size()); ++i) {
    EXPECT_EQ(a.landmarks[i].name, b.landmarks[i].name);
    if (fixed_only && !a.landmarks[i].fixed) continue;
    for (std::size_t k = 0; k < 4; ++k) {
      const Point2 p = a.landmarks[i].corners_px[k], q = b.landmarks[i].corners_px[k];
      m = std::max(m, std::hypot(p.x - q.x - shift_b_to_a.x, p.y - q.y - shift_b_to_a.y));
    }
  }
  return m;
}

// Track a still frame, then bump the camera by a few px: the next frame must already report the
// landmarks where the bumped frame has them (as a fresh full-frame detection finds them).
class CameraBump : public ::testing::TestWithParam<std::array<int, 2>> {};

TEST_P(CameraBump, IsNoticedAndRefittedWithinOneFrame) {
  const int dx = GetParam()[0], dy = GetParam()[1];
  LandmarkDetector det = make_detector("clean.yaml");
  const io::JpegPlanes still = load_planes("clean_00.jpg");
  const io::JpegPlanes bumped = shifted(still, dx, dy);

  const DetectionResult first = det.detect(still.view());
  ASSERT_TRUE(first.ok) << first.error;
  for (int i = 0; i < 5; ++i) {
    const DetectionResult& r = det.detect(still.view());
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(r.tracked);
    EXPECT_EQ(max_corner_diff(r, first, {0, 0}, true), 0.0) << "a still frame keeps the fixed fits exactly";
    EXPECT_LT(max_corner_diff(r, first), 0.01) << "and the effector's fit is refined from where it was";
  }
  EXPECT_EQ(det.fixed_refits(), 0) << "nothing moved: the kept fixed fits stand";

  const DetectionResult after = det.detect(bumped.view());
  ASSERT_TRUE(after.ok) << after.error;
  EXPECT_EQ(det.fixed_refits(), 2) << "both fixed landmarks refitted in the bumped frame";

  LandmarkDetector fresh = make_detector("clean.yaml");
  const DetectionResult& full = fresh.detect(bumped.view());
  ASSERT_TRUE(full.ok) << full.error;
  EXPECT_FALSE(full.tracked);
  // Same pixels, same edges: the refit agrees with a full-frame detection of the bumped frame ...
  EXPECT_LT(max_corner_diff(after, full), 0.02);
  // ... which sees the still frame's landmarks moved by exactly the bump.
  EXPECT_LT(max_corner_diff(after, first, {static_cast<double>(dx), static_cast<double>(dy)}), 0.15);
  // The whole scene moved, so the effector's position relative to the pulleys did not.
  EXPECT_NEAR(after.effector.position_mm.x, first.effector.position_mm.x, 0.1);
  EXPECT_NEAR(after.effector.position_mm.y, first.effector.position_mm.y, 0.1);
  EXPECT_NEAR(after.effector.position_mm.x, full.effector.position_mm.x, 0.02);
  EXPECT_NEAR(after.effector.position_mm.y, full.effector.position_mm.y, 0.02);

  // And the new fit is kept from then on.
  const long refits = det.fixed_refits();
  const DetectionResult& again = det.detect(bumped.view());
  ASSERT_TRUE(again.ok);
  EXPECT_TRUE(again.tracked);
  EXPECT_EQ(det.fixed_refits(), refits);
  EXPECT_EQ(max_corner_diff(again, after, {0, 0}, true), 0.0);
}

// 2 px (the check's fast refit from the kept corners), 6 px and 20 px (the window search).
INSTANTIATE_TEST_SUITE_P(Shifts, CameraBump,
                         ::testing::Values(std::array<int, 2>{2, 0}, std::array<int, 2>{0, -2},
                                           std::array<int, 2>{6, 4}, std::array<int, 2>{-20, 10}));

TEST(KeptFixedLandmarks, RefittedEveryConfiguredNumberOfFrames) {
  Config cfg = load_config(kFrames + "/clean.yaml");
  cfg.vision.tracking = true;
  cfg.vision.fixed_refit_frames = 4;
  auto det = LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(det);
  const io::JpegPlanes still = load_planes("clean_00.jpg");
  for (int i = 0; i < 17; ++i) ASSERT_TRUE(det->detect(still.view()).ok);
  // 16 tracked frames, two landmarks, each refitted every 4th frame (staggered phases).
  EXPECT_GE(det->fixed_refits(), 6);
  EXPECT_LE(det->fixed_refits(), 8);

  cfg.vision.fixed_refit_frames = 1;  // no keeping: every tracked frame refits both
  auto every = LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(every);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(every->detect(still.view()).ok);
  EXPECT_EQ(every->fixed_refits(), 8);
}

// A still camera, the effector moving, fresh sensor noise in every frame: the check's noise
// stays below vision.fixed_moved_px, so the fits are kept (the speed gain holds on real video).
TEST(KeptFixedLandmarks, StillCameraWithSensorNoiseKeepsItsFit) {
  auto det = LandmarkDetector::create(VisionConfig{});
  ASSERT_TRUE(det);
  cv::Mat still = test::background(1920, 1080);
  test::paint_quad(still, test::square({260.3, 170.6}, 84), {42, 38, 196});
  test::paint_quad(still, test::square({1247.8, 170.2}, 84), {42, 38, 196});
  auto scene = [&](Point2 eff, std::uint64_t seed) {
    cv::Mat img = still.clone();
    test::paint_quad(img, test::square(eff, 116.5), {42, 38, 196});
    return test::finish(img, 0.9, 2.5, seed);
  };
  for (int i = 0; i < 8; ++i) {
    const test::Planes p = test::to_ycbcr420(scene({700.0 + 3 * i, 600.0 - 2 * i}, 100 + static_cast<std::uint64_t>(i)));
    const DetectionResult& r = det->detect(p.view());
    ASSERT_TRUE(r.ok) << r.error;
    if (i > 0) {
      EXPECT_TRUE(r.tracked);
    }
  }
  EXPECT_EQ(det->fixed_refits(), 0);
}

// Every category of data/frames as a video: each frame three times (a still camera), then the
// next frame, whose camera is jittered by a few px (a bump). Every call, kept or refitted, must
// meet the accuracy bounds the per-frame tests assert (frames_accuracy_test.cpp).
TEST(KeptFixedLandmarks, RecordedSequencesMeetTheAccuracyBounds) {
  struct Record {
    std::string image, category, config;
    Point2 effector_mm;
    std::vector<std::pair<std::string, std::array<Point2, 4>>> corners;
  };
  std::map<std::string, std::vector<Record>> by_config;
  std::vector<std::string> order;
  {
    std::ifstream in(kFrames + "/truth.jsonl");
    ASSERT_TRUE(in);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const auto j = nlohmann::json::parse(line);
      Record r;
      r.image = j.at("image").get<std::string>();
      r.category = j.at("category").get<std::string>();
      // Random scenes have one frame per config (camera): no sequence to keep landmarks over.
      if (r.category == "random") continue;
      r.config = j.at("config").get<std::string>();
      r.effector_mm = {j.at("effector_mm").at(0).get<double>(), j.at("effector_mm").at(1).get<double>()};
      for (const auto& l : j.at("landmarks")) {
        std::array<Point2, 4> c;
        for (std::size_t k = 0; k < 4; ++k) c[k] = {l.at("corners_px").at(k).at(0).get<double>(), l.at("corners_px").at(k).at(1).get<double>()};
        r.corners.emplace_back(l.at("name").get<std::string>(), c);
      }
      if (!by_config.count(r.config)) order.push_back(r.config);
      by_config[r.config].push_back(r);
    }
  }
  ASSERT_EQ(order.size(), 7u);
  const std::map<std::string, std::array<double, 3>> bounds = {  // corner RMS px, median mm, max mm
      {"clean", {0.12, 0.08, 0.2}}, {"noisy", {0.17, 0.15, 0.4}}, {"distortion", {0.12, 0.15, 0.4}},
      {"tilt", {0.12, 0.15, 0.4}},  {"distractors", {0.12, 0.15, 0.4}}, {"dim", {0.12, 0.15, 0.4}},
      {"parallax", {0.12, 0.15, 0.4}}};
  for (const std::string& config : order) {
    const auto& recs = by_config[config];
    const std::string category = recs.front().category;
    SCOPED_TRACE(category);
    ASSERT_TRUE(bounds.count(category));
    const auto& b = bounds.at(category);
    LandmarkDetector det = make_detector(config);
    double c2 = 0;
    int nc = 0, kept_calls = 0;
    std::vector<double> errs;
    for (const Record& rec : recs) {
      const io::JpegPlanes planes = load_planes(rec.image);
      std::vector<std::array<Point2, 4>> fixed_first;
      for (int call = 0; call < 3; ++call) {
        SCOPED_TRACE(rec.image + " call " + std::to_string(call));
        const long refits_before = det.fixed_refits();
        const DetectionResult& r = det.detect(planes.view());
        ASSERT_TRUE(r.ok) << r.error;
        ASSERT_TRUE(r.has_effector);
        ASSERT_EQ(r.landmarks.size(), rec.corners.size());
        for (const auto& [name, truth] : rec.corners) {
          const auto it = std::find_if(r.landmarks.begin(), r.landmarks.end(), [&](const LandmarkResult& l) { return l.name == name; });
          ASSERT_NE(it, r.landmarks.end()) << name;
          for (std::size_t k = 0; k < 4; ++k) {
            c2 += std::pow(it->corners_px[k].x - truth[k].x, 2) + std::pow(it->corners_px[k].y - truth[k].y, 2);
            ++nc;
          }
        }
        errs.push_back(std::hypot(r.effector.position_mm.x - rec.effector_mm.x, r.effector.position_mm.y - rec.effector_mm.y));
        if (call == 0) {
          for (const auto& l : r.landmarks) {
            if (l.fixed) fixed_first.push_back(l.corners_px);
          }
        } else {
          // The same frame again: the kept fits, exactly, and no refit.
          EXPECT_TRUE(r.tracked);
          EXPECT_EQ(det.fixed_refits(), refits_before);
          std::size_t f = 0;
          for (const auto& l : r.landmarks) {
            if (!l.fixed) continue;
            for (std::size_t k = 0; k < 4; ++k) {
              EXPECT_EQ(l.corners_px[k].x, fixed_first[f][k].x);
              EXPECT_EQ(l.corners_px[k].y, fixed_first[f][k].y);
            }
            ++f;
          }
          ++kept_calls;
        }
      }
    }
    EXPECT_EQ(kept_calls, 2 * static_cast<int>(recs.size()));
    std::sort(errs.begin(), errs.end());
    const double rms = std::sqrt(c2 / nc);
    const double med = errs[errs.size() / 2], mx = errs.back();
    std::printf("  sequence %-12s corner RMS %.3f px, effector median %.3f max %.3f mm, fixed refits %ld\n",
                category.c_str(), rms, med, mx, det.fixed_refits());
    EXPECT_LE(rms, b[0]);
    EXPECT_LE(med, b[1]);
    EXPECT_LE(mx, b[2]);
  }
}

}  // namespace
}  // namespace cdpr::vision
