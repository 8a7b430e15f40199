// Speed of landmark detection on a 1920x1080 frame, single thread (issue 3):
//   baseline  - the starting method done the plain OpenCV way (cv::transform, cv::threshold,
//               cv::erode, cv::findContours, cv::approxPolyDP), from BGR;
//   project   - full-frame detection + sub-pixel refinement + measurement from YCbCr planes (the
//               camera's MJPEG path), from BGR, and in tracking mode (YCbCr, windows only; the
//               fixed landmarks' kept fits checked per frame, and, for comparison, refitted
//               every frame as vision.fixed_refit_frames: 1 does).
// The frame is data/frames/clean_00.jpg (a recorded 4:2:0 JPEG): its native planes and its BGR
// decode. Run: build/release/bench/vision_detect_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include <opencv2/imgcodecs.hpp>

#include "cdpr/vision/detector.hpp"
#include "cdpr/io/jpeg_planes.hpp"
#include "cdpr/vision/scale_method.hpp"

namespace {

using namespace cdpr;
using namespace cdpr::vision;

struct Frame {
  io::JpegPlanes planes;
  cv::Mat bgr;
  BgrView view() const { return {bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step), 3}; }
};

const Frame& frame() {
  static const Frame f = [] {
    const std::string path = std::string(CDPR_SOURCE_DIR) + "/data/frames/clean_00.jpg";
    auto p = io::read_jpeg_planes(path);
    if (!p) {
      std::fprintf(stderr, "%s\n", p.error().message.c_str());
      std::exit(2);
    }
    Frame fr{std::move(*p), cv::imread(path, cv::IMREAD_COLOR)};
    return fr;
  }();
  return f;
}

LandmarkDetector make(bool tracking, int fixed_refit_frames = VisionConfig{}.fixed_refit_frames) {
  VisionConfig cfg;
  cfg.tracking = tracking;
  cfg.fixed_refit_frames = fixed_refit_frames;
  auto d = LandmarkDetector::create(cfg);
  if (!d) std::exit(2);
  return std::move(*d);
}

void BM_Baseline_StartingMethod_OpenCV_BGR(benchmark::State& st) {
  const Frame& f = frame();
  VisionConfig cfg;
  cfg.measurement = "scale";
  DetectionResult r;
  for (auto _ : st) {
    detect_scale(f.view(), cfg, r);
    benchmark::DoNotOptimize(r.effector.position_mm.x);
  }
  if (!r.ok) st.SkipWithError(r.error.c_str());
}
BENCHMARK(BM_Baseline_StartingMethod_OpenCV_BGR)->Unit(benchmark::kMillisecond);

void BM_Project_FullFrame_YCbCr(benchmark::State& st) {
  const Frame& f = frame();
  LandmarkDetector d = make(false);
  const YCbCrView v = f.planes.view();
  bool ok = true;
  for (auto _ : st) {
    const DetectionResult& r = d.detect(v);
    ok = ok && r.ok;
    benchmark::DoNotOptimize(r.effector.position_mm.x);
  }
  if (!ok) st.SkipWithError("detection failed");
}
BENCHMARK(BM_Project_FullFrame_YCbCr)->Unit(benchmark::kMillisecond);

void BM_Project_FullFrame_BGR(benchmark::State& st) {
  const Frame& f = frame();
  LandmarkDetector d = make(false);
  bool ok = true;
  for (auto _ : st) {
    const DetectionResult& r = d.detect_bgr(f.view());
    ok = ok && r.ok;
    benchmark::DoNotOptimize(r.effector.position_mm.x);
  }
  if (!ok) st.SkipWithError("detection failed");
}
BENCHMARK(BM_Project_FullFrame_BGR)->Unit(benchmark::kMillisecond);

void BM_Project_Tracking_YCbCr(benchmark::State& st) {
  const Frame& f = frame();
  LandmarkDetector d = make(true);
  const YCbCrView v = f.planes.view();
  d.detect(v);  // acquire
  bool ok = true;
  for (auto _ : st) {
    const DetectionResult& r = d.detect(v);
    ok = ok && r.ok && r.tracked;
    benchmark::DoNotOptimize(r.effector.position_mm.x);
  }
  if (!ok) st.SkipWithError("tracking lost");
}
BENCHMARK(BM_Project_Tracking_YCbCr)->Unit(benchmark::kMillisecond);

// Tracking with every fixed landmark refitted in every frame (vision.fixed_refit_frames: 1), as
// before the kept fits: what the per-frame check saves.
void BM_Project_Tracking_YCbCr_RefitFixedEveryFrame(benchmark::State& st) {
  const Frame& f = frame();
  LandmarkDetector d = make(true, 1);
  const YCbCrView v = f.planes.view();
  d.detect(v);  // acquire
  bool ok = true;
  for (auto _ : st) {
    const DetectionResult& r = d.detect(v);
    ok = ok && r.ok && r.tracked;
    benchmark::DoNotOptimize(r.effector.position_mm.x);
  }
  if (!ok) st.SkipWithError("tracking lost");
}
BENCHMARK(BM_Project_Tracking_YCbCr_RefitFixedEveryFrame)->Unit(benchmark::kMillisecond);

}  // namespace
