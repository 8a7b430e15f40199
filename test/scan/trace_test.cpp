// The trace centre against the renderer's exact truth: the fitted centre's bias and RMS on clean
// frames, and its RMS against the COG baseline's on the same noisy frames.
#include "cdpr/scan/trace.hpp"

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "cdpr/sim/scan_render.hpp"
#include "scan_support.hpp"

namespace cdpr::scan {
namespace {

// Errors of the kept points whose column has one true crossing.
std::vector<double> errors(const sim::ScanFrame& f, const Trace& t) {
  const auto truth = test::column_truth(f);
  std::vector<double> e;
  for (const auto& p : t.points) {
    const double y = truth[static_cast<std::size_t>(p.x)];
    if (p.kept && std::isfinite(y)) e.push_back(p.y - y);
  }
  return e;
}

sim::ScanScene random_scene(std::mt19937_64& rng, bool connector) {
  sim::ScanScene s;
  s.solid.kind = connector ? sim::ScanSolid::Kind::connector : sim::ScanSolid::Kind::cylinder;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  s.axis_mm = {1.5 * u(rng), 1.5 * u(rng)};
  s.effects.ambient_dn = 8 + 4 * u(rng);
  return s;
}

TEST(ScanTrace, FittedCentreIsUnbiasedOnCleanRenders) {
  std::mt19937_64 rng(11);
  std::vector<double> all;
  for (int i = 0; i < 4; ++i) {
    const bool connector = i % 2 == 1;
    const auto scene = random_scene(rng, connector);
    std::uniform_real_distribution<double> ang(0.0, 360.0), off(2.0, 22.0);
    const sim::ScanView v{off(rng), ang(rng)};
    auto f = sim::render_scan(scene, v, rng());
    ASSERT_TRUE(f) << f.error().message;
    const Trace t = extract_trace(test::view_of(*f));
    const auto e = errors(*f, t);
    ASSERT_GT(e.size(), 150u) << "view " << i;
    all.insert(all.end(), e.begin(), e.end());
  }
  const auto s = test::stats(all);
  std::printf("clean gauss: n %d bias %.4f rms %.4f max %.4f px\n", s.n, s.bias, s.rms, s.max_abs);
  EXPECT_LE(std::abs(s.bias), 0.02);
  EXPECT_LE(s.rms, 0.05);
}

struct Pair {
  std::vector<double> gauss, cog;
};

// Both methods on the same frame, errors over the columns both keep (the fit's trimming).
void compare(const sim::ScanFrame& f, Pair& out) {
  TraceOptions cog_o;
  cog_o.method = TraceMethod::cog;
  const Trace g = extract_trace(test::view_of(f));
  const Trace c = extract_trace(test::view_of(f), cog_o);
  const auto truth = test::column_truth(f);
  std::vector<const TracePoint*> by_col(static_cast<std::size_t>(f.width), nullptr);
  for (const auto& p : c.points) by_col[static_cast<std::size_t>(p.x)] = &p;
  for (const auto& p : g.points) {
    const double y = truth[static_cast<std::size_t>(p.x)];
    const TracePoint* q = by_col[static_cast<std::size_t>(p.x)];
    if (!p.kept || q == nullptr || !std::isfinite(y)) continue;
    out.gauss.push_back(p.y - y);
    out.cog.push_back(q->y - y);
  }
}

// Noisy frames: sensor noise, blur, an ambient gradient, a glint that clips, a dark object
// (albedo 0.25, the laser turned up) in half of them.
TEST(ScanTrace, FitHalvesCogRmsOnNoisyRenders) {
  std::mt19937_64 rng(23);
  Pair e;
  for (int i = 0; i < 4; ++i) {
    auto scene = random_scene(rng, i % 2 == 1);
    std::uniform_real_distribution<double> ang(0.0, 360.0), off(2.0, 22.0), u(0.0, 1.0);
    scene.effects.read_noise_dn = 2.0 + 2.0 * u(rng);
    scene.effects.blur_px = 0.5 + 0.5 * u(rng);
    scene.effects.ambient_gradient_dn = 30.0 * u(rng);
    scene.effects.specular_dn = i == 0 ? 400.0 : 0.0;
    if (i >= 2) {
      scene.effects.albedo = 0.25;
      scene.effects.peak_dn = 400.0;
    }
    auto f = sim::render_scan(scene, {off(rng), ang(rng)}, rng());
    ASSERT_TRUE(f) << f.error().message;
    compare(*f, e);
  }
  ASSERT_GT(e.gauss.size(), 600u);
  const auto sg = test::stats(e.gauss), sc = test::stats(e.cog);
  std::printf("noisy: n %d gauss bias %.4f rms %.4f | cog bias %.4f rms %.4f px\n", sg.n, sg.bias, sg.rms, sc.bias,
              sc.rms);
  EXPECT_LE(std::abs(sg.bias), 0.02);
  EXPECT_LE(2.0 * sg.rms, sc.rms);
}

// Laser speckle moves the light itself: both methods follow it alike (no per-column method can
// remove it; the profile filter along the outline does). The fit must not be worse.
TEST(ScanTrace, SpeckleHitsBothMethodsAlike) {
  std::mt19937_64 rng(31);
  Pair e;
  for (int i = 0; i < 2; ++i) {
    auto scene = random_scene(rng, i == 1);
    scene.effects.speckle = 0.3;
    scene.effects.read_noise_dn = 1.0;
    auto f = sim::render_scan(scene, {5.0 + 10.0 * i, 20.0 + 45.0 * i}, rng());
    ASSERT_TRUE(f) << f.error().message;
    compare(*f, e);
  }
  const auto sg = test::stats(e.gauss), sc = test::stats(e.cog);
  std::printf("speckle 0.3: n %d gauss bias %.4f rms %.4f | cog bias %.4f rms %.4f px\n", sg.n, sg.bias, sg.rms,
              sc.bias, sc.rms);
  EXPECT_LE(std::abs(sg.bias), 0.05);
  EXPECT_LE(sg.rms, 1.05 * sc.rms);
  EXPECT_LE(sg.rms, 0.4);
}

TEST(ScanTrace, EmptyAndDarkImagesGiveNoPoints) {
  EXPECT_TRUE(extract_trace(PlaneView{}).points.empty());
  std::vector<std::uint8_t> dark(100 * 80, 9);
  EXPECT_TRUE(extract_trace(PlaneView{dark.data(), 100, 80, 100}).points.empty());
}

}  // namespace
}  // namespace cdpr::scan
