#include "cdpr/eval/frame_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/calib/camera_file.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/io/jpeg_planes.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::eval {

namespace {

using vision::BgrView;
using vision::CameraIntrinsics;
using vision::DetectionResult;
using vision::LandmarkDetector;
using vision::LandmarkResult;
using vision::Point2;

struct TruthLandmark {
  std::string name;
  Point2 center;
  std::array<Point2, 4> corners;
};

Point2 pt(const nlohmann::json& j) { return {j.at(0).get<double>(), j.at(1).get<double>()}; }

// Corner RMS over the truth landmarks; all_found false if one is missing; counts extras.
double compare(const DetectionResult& r, const std::vector<TruthLandmark>& truth, bool& all_found, int& extras) {
  double s2 = 0;
  int n = 0;
  all_found = true;
  for (const auto& t : truth) {
    const LandmarkResult* hit = nullptr;
    for (const auto& l : r.landmarks) {
      if (l.name == t.name) hit = &l;
    }
    if (!hit || std::hypot(hit->center_px.x - t.center.x, hit->center_px.y - t.center.y) > 3) {
      all_found = false;
      continue;
    }
    for (std::size_t k = 0; k < 4; ++k) {
      s2 += std::pow(hit->corners_px[k].x - t.corners[k].x, 2) + std::pow(hit->corners_px[k].y - t.corners[k].y, 2);
      ++n;
    }
  }
  for (const auto& l : r.landmarks) {
    bool matched = false;
    for (const auto& t : truth) matched = matched || (l.name == t.name && std::hypot(l.center_px.x - t.center.x, l.center_px.y - t.center.y) <= 3);
    if (!matched) ++extras;
  }
  return n ? std::sqrt(s2 / n) : 0;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double err_mm(const DetectionResult& r, Point2 truth) {
  if (!r.has_effector) return -1;
  return std::hypot(r.effector.position_mm.x - truth.x, r.effector.position_mm.y - truth.y);
}

// One line of truth.jsonl.
struct TruthRecord {
  FrameEval fe;  // image and category filled in
  std::vector<TruthLandmark> landmarks;
  Point2 effector_mm;
  std::string config;
};

Result<TruthRecord> parse_truth(const std::string& line, const std::string& where) {
  TruthRecord rec;
  try {
    const auto j = nlohmann::json::parse(line);
    rec.fe.image = j.at("image").get<std::string>();
    rec.fe.category = j.at("category").get<std::string>();
    rec.config = j.at("config").get<std::string>();
    rec.effector_mm = pt(j.at("effector_mm"));
    for (const auto& l : j.at("landmarks")) {
      TruthLandmark t;
      t.name = l.at("name").get<std::string>();
      t.center = pt(l.at("center_px"));
      for (std::size_t k = 0; k < 4; ++k) t.corners[k] = pt(l.at("corners_px").at(k));
      rec.landmarks.push_back(t);
    }
  } catch (const std::exception& e) {
    return fail(where + "bad truth record: " + e.what());
  }
  return rec;
}

// The project's detector and mode `scale` (the starting method) for one category's config.
struct Detectors {
  std::optional<LandmarkDetector> project, scale;
};

Result<void> create_detectors(Detectors& d, const std::string& config_path, bool tracking, const std::string& where) {
  Config cfg;
  try {
    cfg = load_config(config_path);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  std::optional<CameraIntrinsics> cam;
  if (!cfg.camera.intrinsics_file.empty()) {
    auto c = calib::load_camera_intrinsics(cfg.camera.intrinsics_file);
    if (!c) return fail(c.error().message);
    cam = *c;
  }
  cfg.vision.tracking = tracking;  // else independent frames
  auto p = LandmarkDetector::create(cfg.vision, cam);
  if (!p) return fail(where + p.error().message);
  VisionConfig sc = cfg.vision;
  sc.measurement = "scale";
  auto s = LandmarkDetector::create(sc, cam);
  if (!s) return fail(where + s.error().message);
  d.project.emplace(std::move(*p));
  d.scale.emplace(std::move(*s));
  return {};
}

// Both paths (YCbCr planes and BGR) and mode `scale` on one frame.
Result<FrameEval> evaluate_frame(Detectors& d, const std::string& path, const TruthRecord& rec, bool tracking) {
  FrameEval fe = rec.fe;
  auto planes = io::read_jpeg_planes(path);
  if (!planes) return fail(planes.error().message);
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) return fail(path + ": cannot decode");
  const BgrView bv{bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step), 3};
  if (tracking) {
    // First call: full frame, which arms the tracker; the second call is the one evaluated.
    d.project->reset_tracking();
    d.project->detect(planes->view());
  }
  const DetectionResult& r = d.project->detect(planes->view());
  const bool tracked_y = r.tracked;
  fe.mode = std::string(r.mode);
  if (!r.ok) fe.error = r.error;
  bool found_y = false, found_b = false;
  fe.corner_rms_px = compare(r, rec.landmarks, found_y, fe.false_landmarks);
  fe.effector_err_mm = err_mm(r, rec.effector_mm);
  fe.sigma_mm = r.has_effector ? std::hypot(r.effector.sigma_mm.x, r.effector.sigma_mm.y) : 0;
  if (tracking) {
    d.project->reset_tracking();
    d.project->detect_bgr(bv);
  }
  const DetectionResult& rb = d.project->detect_bgr(bv);
  fe.tracked = tracked_y && rb.tracked;
  int extras_b = 0;
  fe.corner_rms_bgr_px = compare(rb, rec.landmarks, found_b, extras_b);
  fe.effector_err_bgr_mm = err_mm(rb, rec.effector_mm);
  if (!rb.ok && fe.error.empty()) fe.error = "bgr: " + rb.error;
  fe.false_landmarks += extras_b;
  fe.all_found = found_y && found_b && r.ok && rb.ok;
  const DetectionResult& rs = d.scale->detect_bgr(bv);
  fe.effector_err_scale_mm = err_mm(rs, rec.effector_mm);
  return fe;
}

CategoryStats category_stats(const std::string& category, const std::vector<FrameEval>& frames) {
  CategoryStats s;
  s.category = category;
  std::vector<double> e, eb, es;
  double c2 = 0, cb2 = 0;
  for (const auto& f : frames) {
    if (f.category != category) continue;
    if (s.frames++ == 0) s.mode = f.mode;
    if (f.all_found) ++s.frames_all_found;
    if (f.tracked) ++s.frames_tracked;
    s.false_landmarks += f.false_landmarks;
    c2 += f.corner_rms_px * f.corner_rms_px;
    cb2 += f.corner_rms_bgr_px * f.corner_rms_bgr_px;
    // A frame whose effector was not found counts as an infinite error.
    e.push_back(f.effector_err_mm < 0 ? INFINITY : f.effector_err_mm);
    eb.push_back(f.effector_err_bgr_mm < 0 ? INFINITY : f.effector_err_bgr_mm);
    if (f.effector_err_scale_mm < 0) {
      ++s.scale_failures;
    } else {
      es.push_back(f.effector_err_scale_mm);
    }
  }
  s.corner_rms_px = std::sqrt(c2 / s.frames);
  s.corner_rms_bgr_px = std::sqrt(cb2 / s.frames);
  s.effector_median_mm = median(e);
  s.effector_max_mm = *std::max_element(e.begin(), e.end());
  s.effector_bgr_median_mm = median(eb);
  s.effector_bgr_max_mm = *std::max_element(eb.begin(), eb.end());
  s.scale_median_mm = median(es);
  s.scale_max_mm = es.empty() ? 0 : *std::max_element(es.begin(), es.end());
  return s;
}

}  // namespace

Result<std::vector<CategoryStats>> evaluate_frame_set(const std::string& truth_path, std::vector<FrameEval>* frames_out,
                                                      bool tracking) {
  std::ifstream in(truth_path);
  if (!in) return fail(truth_path + ": cannot open");
  const std::string dir = directory_of(truth_path);
  std::map<std::string, Detectors> detectors;  // per category config
  std::vector<FrameEval> frames;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    const std::string where = truth_path + ":" + std::to_string(lineno) + ": ";
    auto rec = parse_truth(line, where);
    if (!rec) return std::unexpected(rec.error());
    Detectors& d = detectors[rec->config];
    if (!d.project) {
      if (auto made = create_detectors(d, dir + "/" + rec->config, tracking, where); !made) return std::unexpected(made.error());
    }
    auto fe = evaluate_frame(d, dir + "/" + rec->fe.image, *rec, tracking);
    if (!fe) return std::unexpected(fe.error());
    frames.push_back(std::move(*fe));
  }
  if (frames.empty()) return fail(truth_path + ": no frames");
  std::vector<CategoryStats> stats;  // in order of first appearance
  for (const auto& f : frames) {
    const bool seen = std::any_of(stats.begin(), stats.end(), [&](const CategoryStats& s) { return s.category == f.category; });
    if (!seen) stats.push_back(category_stats(f.category, frames));
  }
  if (frames_out) *frames_out = std::move(frames);
  return stats;
}

std::string markdown_table(const std::vector<CategoryStats>& stats) {
  std::string t =
      "| category | mode | frames | all found | false det. | corner RMS px (YCbCr / BGR) | effector err mm median / max "
      "(YCbCr) | (BGR) | mode `scale` median / max |\n"
      "|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& s : stats) {
    std::snprintf(buf, sizeof buf, "| %s | %s | %d | %d | %d | %.3f / %.3f | %.3f / %.3f | %.3f / %.3f | %.2f / %.2f%s |\n",
                  s.category.c_str(), s.mode.c_str(), s.frames, s.frames_all_found, s.false_landmarks, s.corner_rms_px,
                  s.corner_rms_bgr_px, s.effector_median_mm, s.effector_max_mm, s.effector_bgr_median_mm,
                  s.effector_bgr_max_mm, s.scale_median_mm, s.scale_max_mm,
                  s.scale_failures ? (" (" + std::to_string(s.scale_failures) + " not found)").c_str() : "");
    t += buf;
  }
  return t;
}

}  // namespace cdpr::eval
