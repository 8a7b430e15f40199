// The full 20 x 8 connector scan (160 rendered 752x582 frames, noise, blur and speckle)
// reconstructed from memory: traces, object frame, merging, elliptic Fourier filtering, on 1 and
// 2 threads; the baseline is the trace extraction alone over the same frames (the floor any
// reconstruction pays), and the mesh from the profiles on its own. The calibrations are the
// renderer's exact ones (their own cost is not part of a scan's reconstruction).
#include <benchmark/benchmark.h>

#include "cdpr/scan/mesh.hpp"
#include "cdpr/scan/reconstruct.hpp"
#include "cdpr/sim/scan_render.hpp"

namespace {

using namespace cdpr;

struct Data {
  std::vector<sim::ScanFrame> frames;
  std::vector<scan::ScanImage> images;
  scan::PlaneCalibration plane;
  scan::AxisCalibration axis;
};

const Data& data() {
  static const Data d = [] {
    Data r;
    sim::ScanScene s;
    s.solid.kind = sim::ScanSolid::Kind::connector;
    s.effects.read_noise_dn = 1.5;
    s.effects.blur_px = 0.5;
    s.effects.speckle = 0.15;
    const auto plan = scan::regular_plan(20, 8, 2.0, 1.0);
    for (std::size_t i = 0; i < plan.size(); ++i) {
      r.frames.push_back(*sim::render_scan(s, {plan[i].offset_mm, plan[i].angle_deg}, i + 1));
    }
    for (std::size_t i = 0; i < plan.size(); ++i) {
      r.images.push_back({{r.frames[i].gray.data(), r.frames[i].width, r.frames[i].height, r.frames[i].width}, plan[i]});
    }
    r.plane.homography = s.camera.plane_homography();
    r.plane.image_width = s.camera.width;
    r.plane.image_height = s.camera.height;
    r.axis.centre_mm = s.axis_mm;
    return r;
  }();
  return d;
}

void BM_Reconstruct20x8(benchmark::State& state) {
  const Data& d = data();
  scan::ReconstructOptions o;
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto r = scan::reconstruct_scan(d.images, d.plane, d.axis, o);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r->sections.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(d.images.size()));
}

void BM_BaselineTraceOnly160(benchmark::State& state) {
  const Data& d = data();
  for (auto _ : state) {
    for (const auto& im : d.images) {
      auto t = scan::extract_trace(im.image);
      benchmark::DoNotOptimize(t.points.data());
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(d.images.size()));
}

void BM_MeshFromProfiles(benchmark::State& state) {
  const Data& d = data();
  auto r = scan::reconstruct_scan(d.images, d.plane, d.axis);
  std::vector<scan::StackSection> st;
  for (const auto& s : r->sections) st.push_back({s.offset_mm, s.profile.profile});
  for (auto _ : state) {
    auto m = scan::stack_mesh(st);
    benchmark::DoNotOptimize(m->triangles.data());
  }
}

BENCHMARK(BM_BaselineTraceOnly160)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Reconstruct20x8)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MeshFromProfiles)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
