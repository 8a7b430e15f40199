// Simulated camera speed: one 1080p frame of a moving robot rendered and JPEG-encoded by
// SimCamera (static layer once, moving parts per frame, libturbojpeg into a reused buffer)
// against the baseline in the same binary, the full render_scene() + encode_jpeg() of the same
// scene and pose. The poses walk a 100 mm circle so every frame differs. Single thread.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "cdpr/config/config.hpp"
#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/sim_camera.hpp"

namespace {

std::unique_ptr<cdpr::sim::SimCamera> camera_for(const std::string& scene, benchmark::State& state) {
  cdpr::Config cfg = cdpr::load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.sim.camera.scene = scene;
  auto cam = cdpr::sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  if (!cam) {
    state.SkipWithError(cam.error().message.c_str());
    return nullptr;
  }
  return std::move(*cam);
}

Eigen::Vector2d on_circle(std::int64_t i) {
  const double a = 0.05 * static_cast<double>(i);
  return {470.0 + 50.0 * std::cos(a), 450.0 + 50.0 * std::sin(a)};
}

void sim_camera_jpeg(benchmark::State& state, const char* scene) {
  auto cam = camera_for(scene, state);
  if (!cam) return;
  std::vector<std::uint8_t> jpeg;
  std::int64_t i = 0;
  for (auto _ : state) {
    if (!cam->render_jpeg(on_circle(i++), jpeg)) state.SkipWithError("render failed");
    benchmark::DoNotOptimize(jpeg.data());
  }
  state.counters["jpeg_kB"] = static_cast<double>(jpeg.size()) / 1000.0;
}

void render_scene_jpeg(benchmark::State& state, const char* scene) {
  auto cam = camera_for(scene, state);
  if (!cam) return;
  const cdpr::sim::SceneSpec spec = cam->spec();
  std::int64_t i = 0;
  for (auto _ : state) {
    auto f = cdpr::sim::render_scene(spec, on_circle(i++));
    auto j = cdpr::sim::encode_jpeg(f->image, cam->options().jpeg_quality);
    benchmark::DoNotOptimize(j->data());
  }
}

void BM_SimCameraRenderJpeg1080pClean(benchmark::State& state) { sim_camera_jpeg(state, "clean"); }
void BM_SimCameraRenderJpeg1080pNoisy(benchmark::State& state) { sim_camera_jpeg(state, "noisy"); }
void BM_SimCameraRenderJpeg1080pDistortion(benchmark::State& state) { sim_camera_jpeg(state, "distortion"); }
void BM_SimCameraRenderOnly1080pClean(benchmark::State& state) {
  auto cam = camera_for("clean", state);
  if (!cam) return;
  std::int64_t i = 0;
  for (auto _ : state) {
    if (!cam->render(on_circle(i++))) state.SkipWithError("render failed");
    benchmark::DoNotOptimize(cam->image().bgr.data());
  }
}
void BM_BaselineRenderSceneJpeg1080pClean(benchmark::State& state) { render_scene_jpeg(state, "clean"); }
void BM_BaselineRenderSceneJpeg1080pNoisy(benchmark::State& state) { render_scene_jpeg(state, "noisy"); }

BENCHMARK(BM_SimCameraRenderJpeg1080pClean)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCameraRenderJpeg1080pNoisy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCameraRenderJpeg1080pDistortion)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SimCameraRenderOnly1080pClean)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BaselineRenderSceneJpeg1080pClean)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BaselineRenderSceneJpeg1080pNoisy)->Unit(benchmark::kMillisecond);

}  // namespace
