// Trace extraction on one rendered 752x582 scan frame: the Gaussian fit per column against the
// COG baseline (the same frame, the same trimming). A 20 x 8 scan is 160 such frames.
#include <benchmark/benchmark.h>

#include "cdpr/scan/trace.hpp"
#include "cdpr/sim/scan_render.hpp"

namespace {

const cdpr::sim::ScanFrame& frame() {
  static const cdpr::sim::ScanFrame f = [] {
    cdpr::sim::ScanScene s;
    s.solid.kind = cdpr::sim::ScanSolid::Kind::connector;
    s.effects.read_noise_dn = 2.0;
    return *cdpr::sim::render_scan(s, {10.0, 30.0}, 1);
  }();
  return f;
}

void run(benchmark::State& state, cdpr::scan::TraceMethod m) {
  const auto& f = frame();
  const cdpr::PlaneView v{f.gray.data(), f.width, f.height, f.width};
  cdpr::scan::TraceOptions o;
  o.method = m;
  for (auto _ : state) {
    auto t = cdpr::scan::extract_trace(v, o);
    benchmark::DoNotOptimize(t.points.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_TraceCog(benchmark::State& s) { run(s, cdpr::scan::TraceMethod::cog); }
void BM_TraceGaussFit(benchmark::State& s) { run(s, cdpr::scan::TraceMethod::gauss); }
BENCHMARK(BM_TraceCog)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TraceGaussFit)->Unit(benchmark::kMillisecond);

}  // namespace
