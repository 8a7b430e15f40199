// Scene renderer speed: exact-coverage rasterisation of a landmark against the usual way of
// anti-aliasing with known truth (16 x 16 point supersampling per pixel, the baseline), and a
// whole 1080p frame (render, JPEG). Single thread.
#include <array>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/scene_frameset.hpp"
#include "cdpr/sim/scene_raster.hpp"

namespace {

using cdpr::sim::CoverageRaster;

// The effector landmark (111 px) turned by 17 degrees at a sub-pixel position.
std::array<Eigen::Vector2d, 4> landmark() {
  const Eigen::Vector2d c(913.3721, 487.0917), u(std::cos(0.2967), std::sin(0.2967)), v(-u.y(), u.x());
  const double h = 55.5;
  return {c - h * (u + v), c + h * (u - v), c + h * (u + v), c - h * (u - v)};
}

void BM_LandmarkExactCoverage(benchmark::State& state) {
  const auto sq = landmark();
  CoverageRaster raster;
  for (auto _ : state) {
    raster.rasterize(sq, 1920, 1080);
    benchmark::DoNotOptimize(raster.at(raster.cols() / 2, raster.rows() / 2));
  }
}
BENCHMARK(BM_LandmarkExactCoverage);

// Baseline: n x n point samples per pixel of the bounding box, inside test by edge functions.
void BM_LandmarkSupersampled16(benchmark::State& state) {
  const auto sq = landmark();
  constexpr int n = 16;
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& p : sq) {
    min_x = std::min(min_x, p.x()), max_x = std::max(max_x, p.x());
    min_y = std::min(min_y, p.y()), max_y = std::max(max_y, p.y());
  }
  const int x0 = static_cast<int>(std::floor(min_x + 0.5)), x1 = static_cast<int>(std::floor(max_x + 0.5));
  const int y0 = static_cast<int>(std::floor(min_y + 0.5)), y1 = static_cast<int>(std::floor(max_y + 0.5));
  std::vector<double> cov(static_cast<std::size_t>((x1 - x0 + 1) * (y1 - y0 + 1)));
  for (auto _ : state) {
    std::size_t k = 0;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        int inside = 0;
        for (int sy = 0; sy < n; ++sy) {
          for (int sx = 0; sx < n; ++sx) {
            const double px = x - 0.5 + (sx + 0.5) / n, py = y - 0.5 + (sy + 0.5) / n;
            bool in = true;
            for (int e = 0; e < 4 && in; ++e) {
              const auto& a = sq[static_cast<std::size_t>(e)];
              const auto& b = sq[static_cast<std::size_t>((e + 1) % 4)];
              in = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x()) >= 0;
            }
            inside += in ? 1 : 0;
          }
        }
        cov[k++] = inside / double(n * n);
      }
    }
    benchmark::DoNotOptimize(cov.data());
  }
}
BENCHMARK(BM_LandmarkSupersampled16);

void render_category(benchmark::State& state, const char* category) {
  auto spec = cdpr::sim::category_spec(category, 0);
  if (!spec) {
    state.SkipWithError(spec.error().message.c_str());
    return;
  }
  for (auto _ : state) {
    auto f = cdpr::sim::render_scene(*spec, {400.0, 500.0});
    benchmark::DoNotOptimize(f->image.bgr.data());
  }
}
void BM_RenderFrame1080pClean(benchmark::State& state) { render_category(state, "clean"); }
void BM_RenderFrame1080pNoisy(benchmark::State& state) { render_category(state, "noisy"); }
void BM_RenderFrame1080pDistortion(benchmark::State& state) { render_category(state, "distortion"); }
void BM_RenderFrame1080pDistractors(benchmark::State& state) { render_category(state, "distractors"); }
BENCHMARK(BM_RenderFrame1080pClean)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrame1080pNoisy)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrame1080pDistortion)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFrame1080pDistractors)->Unit(benchmark::kMillisecond);

void BM_EncodeJpeg1080pQ85(benchmark::State& state) {
  auto spec = cdpr::sim::category_spec("clean", 0);
  auto f = cdpr::sim::render_scene(*spec, {400.0, 500.0});
  for (auto _ : state) {
    auto j = cdpr::sim::encode_jpeg(f->image, 85);
    benchmark::DoNotOptimize(j->data());
  }
}
BENCHMARK(BM_EncodeJpeg1080pQ85)->Unit(benchmark::kMillisecond);

}  // namespace
