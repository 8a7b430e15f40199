// Decoding one 1920x1080 MJPEG frame (4:2:2, quality 85, like a C920's): the project's path,
// libturbojpeg straight into pooled YCbCr planes (io/mjpeg_decoder), against the usual
// baseline, cv::imdecode to a BGR image (allocates and colour-converts every frame).
// The frame is synthesised in the binary (gradients, noise, red squares), seeded.
// Run: build-*/bench/mjpeg_decode_bench
#include <benchmark/benchmark.h>
#include <turbojpeg.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <vector>

#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"

namespace {

constexpr int kW = 1920, kH = 1080;

const std::vector<std::uint8_t>& frame_jpeg() {
  static const std::vector<std::uint8_t> jpeg = [] {
    std::vector<std::uint8_t> bgr(static_cast<std::size_t>(kW * kH * 3));
    std::mt19937 rng(42);
    std::uniform_int_distribution<int> noise(-6, 6);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        std::uint8_t* p = &bgr[static_cast<std::size_t>((y * kW + x) * 3)];
        const bool red = ((x / 240) % 3 == 1) && ((y / 240) % 2 == 1);
        const int base[3] = {red ? 40 : 90 + x / 24, red ? 35 : 100 + y / 18, red ? 200 : 110};
        for (int c = 0; c < 3; ++c) p[c] = static_cast<std::uint8_t>(std::clamp(base[c] + noise(rng), 0, 255));
      }
    tjhandle h = tjInitCompress();
    unsigned char* out = nullptr;
    unsigned long size = 0;
    tjCompress2(h, bgr.data(), kW, kW * 3, kH, TJPF_BGR, &out, &size, TJSAMP_422, 85, 0);
    std::vector<std::uint8_t> v(out, out + size);
    tjFree(out);
    tjDestroy(h);
    return v;
  }();
  return jpeg;
}

void BM_TurbojpegToPooledPlanes(benchmark::State& state) {
  const auto& jpeg = frame_jpeg();
  cdpr::io::FrameBuffer buf(kW, kH);
  cdpr::io::MjpegDecoder dec;
  for (auto _ : state) {
    auto r = dec.decode(jpeg, buf);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(buf.y_data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["jpeg_kB"] = static_cast<double>(jpeg.size()) / 1024.0;
}

void BM_OpenCvImdecodeBgr_baseline(benchmark::State& state) {
  const auto& jpeg = frame_jpeg();
  const cv::Mat raw(1, static_cast<int>(jpeg.size()), CV_8UC1, const_cast<std::uint8_t*>(jpeg.data()));
  for (auto _ : state) {
    cv::Mat bgr = cv::imdecode(raw, cv::IMREAD_COLOR);
    if (bgr.empty()) state.SkipWithError("imdecode failed");
    benchmark::DoNotOptimize(bgr.data);
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_TurbojpegToPooledPlanes)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvImdecodeBgr_baseline)->Unit(benchmark::kMillisecond);

}  // namespace
