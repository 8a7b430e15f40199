// The detector on a seeded set of randomised scenes it was not tuned to (sim::random_scene: the
// landmarks' surroundings, light, optics, lens, pose and JPEG encoder all varied), judged per
// condition and pooled against exact truth, and printed as a table. The targets:
//   - every landmark found, no false landmark;
//   - corner RMS at JPEG q85 <= 0.12 px in every condition, uncompressed <= 0.05 px;
//   - effector error median <= 0.08 mm, p95 <= 0.2 mm, max <= 0.3 mm with light noise, median
//     <= 0.15 mm and max <= 0.4 mm under every other condition (the scene's own JPEG: quality
//     70-95, turbojpeg 4:2:0 / 4:2:2 or OpenCV 4:2:0);
//   - the reported 1-sigma honest: |error| / sigma <= 3 in 99 % of frames.
// Not all are met yet: the test asserts those that are and pins the rest where they stand.
// The JPEGs are decoded to their native YCbCr planes (the camera's path). CDPR_RANDOM_SCENES=N
// sets the frames per condition (default 38: 304 frames, about a minute). Diagnostics:
// CDPR_RANDOM_SCENES_CONDITION=NAME runs one condition (no pooled bounds), and
// CDPR_RANDOM_SCENES_SIDES=FILE writes every side's signed offset from its truth (CSV: condition,
// seed, variant own/q85/raw, landmark, side, normal offset at the side's middle px (+ outward),
// rotation px (end-to-end difference), profiles kept, edge RMS px), to find which sides, of which
// scenes, make up the corner RMS; CDPR_RANDOM_SCENES_FRAMES=1 prints each frame's own-JPEG corner
// RMS, effector error and |error| / sigma, and its q85 corner RMS (to compare two builds frame by
// frame, or seen seeds against unseen ones).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "cdpr/sim/random_scene.hpp"
#include "cdpr/vision/detector.hpp"
#include "cdpr/io/jpeg_planes.hpp"

namespace cdpr::vision {
namespace {

using sim::SceneCondition;

int frames_per_condition() {
  if (const char* v = std::getenv("CDPR_RANDOM_SCENES")) return std::max(1, std::atoi(v));
  return 38;
}

// The config a user would write for the scene: its landmark layout, measurement `auto`, the
// intrinsics where the condition calls for them, and in dim light a lower binarisation threshold
// (as data/frames' dim config).
VisionConfig user_config(const sim::RandomScene& r) {
  VisionConfig cfg;
  cfg.fixed_landmarks.clear();
  for (const auto& f : r.spec.fixed_landmarks) cfg.fixed_landmarks.push_back({f.name, f.size_mm, f.center_mm});
  cfg.effector_size_mm = r.spec.effector_size_mm;
  cfg.effector_plane_offset_mm = r.spec.effector_plane_offset_mm;
  cfg.tracking = false;
  if (r.condition == SceneCondition::dim_gradient) cfg.excess_red_threshold = 20;
  return cfg;
}

std::optional<CameraIntrinsics> user_intrinsics(const sim::RandomScene& r) {
  if (!r.intrinsics_known) return std::nullopt;
  const auto& k = r.spec.camera;
  CameraIntrinsics c;
  c.fx = k.fx_px, c.fy = k.fy_px, c.cx = k.cx_px, c.cy = k.cy_px;
  for (std::size_t i = 0; i < 5; ++i) c.dist[i] = k.distortion[i];
  c.width = k.width_px, c.height = k.height_px;
  return c;
}

struct FrameScore {
  bool all_found = false;
  int false_landmarks = 0;
  double corner_rms_px = 0;  ///< of the detection judged (NaN when not all found)
  double effector_err_mm = 0, effector_z = 0;
};

// Scores one detection against the truth: every truth landmark must be reported by name.
FrameScore score(const DetectionResult& r, const sim::SceneTruth& truth, const Eigen::Vector2d& eff_mm) {
  FrameScore s;
  if (!r.ok || r.landmarks.size() != truth.landmarks.size()) {
    s.false_landmarks = r.ok ? static_cast<int>(r.landmarks.size()) - static_cast<int>(truth.landmarks.size()) : 0;
    return s;
  }
  double s2 = 0;
  int n = 0;
  for (const auto& t : truth.landmarks) {
    const LandmarkResult* hit = nullptr;
    for (const auto& l : r.landmarks) {
      if (l.name == t.name) hit = &l;
    }
    if (!hit) return s;
    for (std::size_t k = 0; k < 4; ++k) {
      s2 += std::pow(hit->corners_px[k].x - t.corners_px[k].x(), 2) + std::pow(hit->corners_px[k].y - t.corners_px[k].y(), 2);
      ++n;
    }
    // A reported landmark far from its truth is a false landmark (it took another's name).
    if (std::hypot(hit->center_px.x - t.center_px.x(), hit->center_px.y - t.center_px.y()) > 5.0) ++s.false_landmarks;
  }
  s.all_found = s.false_landmarks == 0;
  s.corner_rms_px = std::sqrt(s2 / n);
  const double ex = r.effector.position_mm.x - eff_mm.x(), ey = r.effector.position_mm.y - eff_mm.y();
  s.effector_err_mm = std::hypot(ex, ey);
  s.effector_z = std::max(std::abs(ex) / r.effector.sigma_mm.x, std::abs(ey) / r.effector.sigma_mm.y);
  return s;
}

// Every side's signed normal offset from its truth (see the file's comment), appended to `out`.
void write_sides(std::FILE* out, const DetectionResult& r, const sim::SceneTruth& truth, const std::string& what,
                 const char* variant) {
  if (!out || !r.ok) return;
  for (const auto& t : truth.landmarks) {
    for (const auto& l : r.landmarks) {
      if (l.name != t.name) continue;
      for (std::size_t k = 0; k < 4; ++k) {
        const Eigen::Vector2d a = t.corners_px[k], b = t.corners_px[(k + 1) % 4];
        const Eigen::Vector2d u = (b - a).normalized(), nrm{u.y(), -u.x()};
        const double oa = nrm.dot(Eigen::Vector2d{l.corners_px[k].x, l.corners_px[k].y} - a);
        const double ob = nrm.dot(Eigen::Vector2d{l.corners_px[(k + 1) % 4].x, l.corners_px[(k + 1) % 4].y} - b);
        std::fprintf(out, "%s,%s,%s,%zu,%.4f,%.4f,%d,%.4f\n", what.c_str(), variant, t.name.c_str(), k, 0.5 * (oa + ob),
                     ob - oa, l.profiles_per_side[k], l.edge_rms_px[k]);
      }
    }
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? std::nan("") : std::sqrt(s / static_cast<double>(v.size()));
}

struct ConditionStats {
  int frames = 0, found = 0, false_landmarks = 0;
  std::vector<double> corner_own, corner_q85, corner_raw, err_mm, z;
};

TEST(RandomScenes, PerConditionAccuracyAgainstTruth) {
  const int n = frames_per_condition();
  const char* only = std::getenv("CDPR_RANDOM_SCENES_CONDITION");
  const char* sides_path = std::getenv("CDPR_RANDOM_SCENES_SIDES");
  const bool frame_lines = std::getenv("CDPR_RANDOM_SCENES_FRAMES") != nullptr;
  std::FILE* sides = sides_path ? std::fopen(sides_path, "w") : nullptr;
  sim::RenderScratch scratch;
  ConditionStats pooled;
  std::printf("| condition | frames | all found | false | corner RMS px own JPEG / q85 / raw | (median frame, q85) | effector mm median / p95 / max | |err|/sigma p99 |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const SceneCondition c : sim::scene_conditions()) {
    if (only && sim::condition_name(c) != only) continue;
    ConditionStats st;
    for (int i = 0; i < n; ++i) {
      const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(i);
      const sim::RandomScene scene = sim::random_scene(seed, c);
      auto frame = sim::render_scene(scene.spec, scene.effector_mm, scratch);
      ASSERT_TRUE(frame) << frame.error().message;
      auto det = LandmarkDetector::create(user_config(scene), user_intrinsics(scene));
      ASSERT_TRUE(det) << det.error().message;
      const std::string what = std::string(sim::condition_name(c)) + " seed " + std::to_string(seed);
      const std::string csv_key = std::string(sim::condition_name(c)) + "," + std::to_string(seed);
      // The scene's own JPEG (its quality, encoder and subsampling) through the daemon's decoder.
      auto jpeg = sim::encode_jpeg(frame->image, scene.jpeg);
      ASSERT_TRUE(jpeg) << jpeg.error().message;
      auto planes = io::decode_jpeg_planes(*jpeg);
      ASSERT_TRUE(planes) << what;
      const DetectionResult& r_own = det->detect(planes->view());
      const FrameScore own = score(r_own, frame->truth, scene.effector_mm);
      write_sides(sides, r_own, frame->truth, csv_key, "own");
      ++st.frames;
      st.false_landmarks += own.false_landmarks;
      if (own.all_found && own.corner_rms_px > 0.3) std::printf("  inaccurate: %s: corner RMS %.2f px\n", what.c_str(), own.corner_rms_px);
      if (!own.all_found) std::printf("  missed: %s: %s\n", what.c_str(), r_own.ok ? "a landmark far from its truth" : r_own.error.c_str());
      if (own.all_found) {
        ++st.found;
        st.corner_own.push_back(own.corner_rms_px);
        st.err_mm.push_back(own.effector_err_mm);
        st.z.push_back(own.effector_z);
      }
      // The same frame at q85 (same encoder and subsampling), for the corner bound.
      sim::JpegOptions q85 = scene.jpeg;
      q85.quality = 85;
      auto jpeg85 = sim::encode_jpeg(frame->image, q85);
      ASSERT_TRUE(jpeg85) << what;
      auto planes85 = io::decode_jpeg_planes(*jpeg85);
      ASSERT_TRUE(planes85) << what;
      const DetectionResult& r85 = det->detect(planes85->view());
      write_sides(sides, r85, frame->truth, csv_key, "q85");
      const FrameScore s85 = score(r85, frame->truth, scene.effector_mm);
      if (s85.all_found) st.corner_q85.push_back(s85.corner_rms_px);
      if (own.all_found && frame_lines) {
        std::printf("  frame %s: corner RMS %.4f px, effector %.4f mm, %.2f sigma, q85 corner RMS %.4f px\n", what.c_str(),
                    own.corner_rms_px, own.effector_err_mm, own.effector_z, s85.all_found ? s85.corner_rms_px : -1.0);
      }
      // Uncompressed, every 2nd frame (the BGR path).
      if (i % 2 == 0) {
        const sim::Image& im = frame->image;
        const BgrView v{im.bgr.data(), im.width, im.height, 3 * static_cast<std::ptrdiff_t>(im.width), 3};
        const DetectionResult& rr = det->detect_bgr(v);
        write_sides(sides, rr, frame->truth, csv_key, "raw");
        const FrameScore raw = score(rr, frame->truth, scene.effector_mm);
        if (raw.all_found) st.corner_raw.push_back(raw.corner_rms_px);
      }
    }
    const double med = quantile(st.err_mm, 0.5), p95 = quantile(st.err_mm, 0.95), mx = quantile(st.err_mm, 1.0);
    std::printf("| %s | %d | %d | %d | %.3f / %.3f / %.3f | %.3f | %.3f / %.3f / %.3f | %.2f |\n",
                std::string(sim::condition_name(c)).c_str(), st.frames, st.found, st.false_landmarks, rms(st.corner_own),
                rms(st.corner_q85), rms(st.corner_raw), quantile(st.corner_q85, 0.5), med, p95, mx, quantile(st.z, 0.99));
    // The effector's median error meets its bound in every condition (the hardest surroundings
    // 0.112 mm when last measured).
    const bool light = c == SceneCondition::light_noise;
    if (n >= 20) {
      EXPECT_LE(med, light ? 0.08 : 0.15) << sim::condition_name(c);
    }
    // The uncompressed corner target (0.05 px) holds where nothing along a side is as red or as
    // sharp as the landmark's edge: light noise 0.023, lens distortion 0.033, tilt 0.029, plane
    // offset 0.015, distractors 0.012 px.
    const bool raw_target = light || c == SceneCondition::distortion || c == SceneCondition::tilt ||
                            c == SceneCondition::plane_offset || c == SceneCondition::distractors;
    if (raw_target && n >= 20) {
      EXPECT_LE(rms(st.corner_raw), 0.05) << sim::condition_name(c);
    }
    using Column = std::vector<double> ConditionStats::*;
    for (Column v : {&ConditionStats::corner_own, &ConditionStats::corner_q85, &ConditionStats::corner_raw,
                     &ConditionStats::err_mm, &ConditionStats::z}) {
      (pooled.*v).insert((pooled.*v).end(), (st.*v).begin(), (st.*v).end());
    }
    pooled.frames += st.frames;
    pooled.found += st.found;
    pooled.false_landmarks += st.false_landmarks;
  }
  std::printf("| pooled | %d | %d | %d | %.3f / %.3f / %.3f | %.3f | %.3f / %.3f / %.3f | %.2f |\n", pooled.frames,
              pooled.found, pooled.false_landmarks, rms(pooled.corner_own), rms(pooled.corner_q85), rms(pooled.corner_raw),
              quantile(pooled.corner_q85, 0.5),
              quantile(pooled.err_mm, 0.5), quantile(pooled.err_mm, 0.95), quantile(pooled.err_mm, 1.0),
              quantile(pooled.z, 0.99));
  // No false landmark; the rest of the targets are not met yet on these scenes, and these pins
  // (the values last measured, with a margin) keep what has been reached from slipping back.
  // Targets: every landmark found; corner RMS <= 0.12 px at q85 and <= 0.05 px uncompressed;
  // |error| / sigma <= 3 in 99 % of frames; light noise p95 <= 0.2 mm and max <= 0.3 mm, others
  // max <= 0.4 mm.
  if (sides) std::fclose(sides);
  if (n >= 20 && !only) {
    EXPECT_EQ(pooled.false_landmarks, 0);                              // a target that holds
    EXPECT_GE(pooled.found, static_cast<int>(0.94 * pooled.frames));  // 289 of 304
    EXPECT_LE(rms(pooled.corner_raw), 0.078);                          // 0.068 px
    EXPECT_LE(rms(pooled.corner_q85), 0.16);                           // 0.148 px
    EXPECT_LE(quantile(pooled.err_mm, 0.5), 0.08);                     // 0.066 mm
    EXPECT_LE(quantile(pooled.err_mm, 0.95), 0.31);                    // 0.299 mm
    EXPECT_LE(quantile(pooled.z, 0.99), 3.0);                          // 2.74
  }
}

}  // namespace
}  // namespace cdpr::vision
