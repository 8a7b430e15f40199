// The random surroundings of the landmarks (random_scene.hpp): what a real landmark's edges are
// seen against, drawn widely in every condition and at their hardest in `surroundings`.
#include <algorithm>
#include <array>
#include <cmath>

#include "random_parts.hpp"

namespace cdpr::sim::detail {

Bgr vary(SceneRng& rng, const Bgr& base, double spread, double tint) {
  const double k = rng.uniform(1.0 - spread, 1.0 + spread);
  auto ch = [&](double v) { return std::clamp(v * k * rng.uniform(1.0 - tint, 1.0 + tint), 0.0, 235.0); };
  const double b = ch(base.b), g = ch(base.g), r = ch(base.r);
  return {b, g, r};
}

Bgr grey(SceneRng& rng, double lo, double hi) {
  // A slight tint, kept well below an excess-red detector's threshold (2 R - G - B < ~20 DN).
  const double v = rng.uniform(lo, hi);
  return vary(rng, {v, v, v}, 0.0, 0.02);
}

Bgr reddish(SceneRng& rng) {
  // BGR: orange card, light and dark wood, pink paper.
  static constexpr std::array<Bgr, 4> kinds{Bgr{40, 120, 215}, Bgr{90, 140, 190}, Bgr{45, 75, 125}, Bgr{170, 140, 225}};
  return vary(rng, kinds[rng.next() % kinds.size()], 0.12, 0.06);
}

bool chance(SceneRng& rng, double p) { return rng.uniform(0.0, 1.0) < p; }

int pick(SceneRng& rng, int lo, int hi) { return lo + static_cast<int>(rng.next() % static_cast<std::uint64_t>(hi - lo + 1)); }

namespace {

// Pixels per mm at a landmark, from its truth (its top side's image length).
double px_per_mm(const LandmarkTruth& t) { return (t.corners_px[1] - t.corners_px[0]).norm() / t.size_mm; }

int landmark_ref(const SceneSpec& spec, std::size_t i) {
  return i < spec.fixed_landmarks.size() ? static_cast<int>(i) : kEffectorLandmark;
}

void pulleys(SceneSpec& spec, SceneRng& rng, Hardness hardness) {
  // The 80 mm landmark's diagonal is 113 mm: a smaller disk lets its corners stick out over the
  // frame behind it.
  const double hi = hardness == Hardness::hardest ? 100.0 : 140.0;
  for (std::size_t i = 0; i < spec.pulleys_mm.size(); ++i) {
    spec.pulley_diameters_mm[i] = rng.uniform(55.0, hi);
    spec.pulley_colours[i] = chance(rng, 0.1) ? reddish(rng) : grey(rng, 40.0, 190.0);
  }
}

// A strip's look: a light or dark bar, a reddish part, or (textured) a high-contrast pattern.
// Returns whether it is reddish.
bool strip_look(SideStrip& s, SceneRng& rng, bool textured) {
  const bool red = !textured && chance(rng, 0.12);
  s.colour = red ? reddish(rng) : (chance(rng, 0.5) ? grey(rng, 150, 215) : grey(rng, 25, 70));
  if (!textured) return red;
  static constexpr std::array<StripTexture, 3> kinds{StripTexture::checker, StripTexture::stripes_along,
                                                     StripTexture::stripes_across};
  s.texture = kinds[rng.next() % kinds.size()];
  s.texture_period_px = rng.uniform(2.0, 6.0);
  s.colour = grey(rng, 170, 225);
  s.texture_colour = grey(rng, 15, 50);
  return false;
}

void strips(SceneSpec& spec, const SceneTruth& truth, SceneRng& rng, Hardness hardness) {
  const bool hard = hardness == Hardness::hardest;
  for (std::size_t i = 0; i < truth.landmarks.size(); ++i) {
    const LandmarkTruth& t = truth.landmarks[i];
    const double mm_per_px = 1.0 / px_per_mm(t);
    std::array<int, 4> sides{0, 1, 2, 3};
    for (int k = 3; k > 0; --k) std::swap(sides[static_cast<std::size_t>(k)], sides[rng.next() % static_cast<std::uint64_t>(k + 1)]);
    const int n = hard ? pick(rng, 2, 4) : pick(rng, 0, 3);
    for (int k = 0; k < n; ++k) {
      SideStrip s;
      s.landmark = landmark_ref(spec, i);
      s.side = sides[static_cast<std::size_t>(k)];
      // The first strip of a hard scene is textured; otherwise a third are.
      const bool textured = hard ? k == 0 || chance(rng, 0.3) : chance(rng, 0.35);
      const bool red = strip_look(s, rng, textured);
      // Texture from 0-5 px (0-2 hard) of the edge; bars 1-15 mm (1-3 hard); reddish parts
      // 3-15 mm, so they touch the paper's excess red only in the hardest scenes.
      s.gap_mm = textured ? rng.uniform(0.0, hard ? 2.0 : 5.0) * mm_per_px
                          : rng.uniform(red && !hard ? 3.0 : 1.0, hard ? 3.0 : 15.0);
      s.width_mm = rng.uniform(3.0, 30.0);
      s.length_mm = rng.uniform(0.6, 1.8) * t.size_mm;
      s.offset_mm = rng.uniform(-0.3, 0.3) * t.size_mm;
      spec.side_strips.push_back(s);
    }
  }
}

void light(SceneSpec& spec, const SceneTruth& truth, SceneRng& rng, Hardness hardness) {
  const double p_shadow = hardness == Hardness::hardest ? 0.8 : 0.5;
  for (std::size_t i = 0; i < truth.landmarks.size(); ++i) {
    const double side_px = (truth.landmarks[i].corners_px[1] - truth.landmarks[i].corners_px[0]).norm();
    if (chance(rng, p_shadow)) {
      ShadowBand b;
      b.landmark = landmark_ref(spec, i);
      b.angle_deg = rng.uniform(0.0, 180.0);
      b.offset_px = rng.uniform(-0.5, 0.5) * side_px;
      // A cable's shadow is a few px wide, a bar's tens.
      b.width_px = chance(rng, 0.6) ? rng.uniform(3.0, 10.0) : rng.uniform(20.0, 80.0);
      b.factor = rng.uniform(0.5, 0.85);
      b.softness_px = chance(rng, 0.4) ? 0.0 : rng.uniform(1.0, 10.0);
      // Local, as the shadow of a cable or bracket near the landmark is.
      b.length_px = rng.uniform(2.0, 5.0) * side_px;
      spec.shadow_bands.push_back(b);
    }
    if (chance(rng, 0.5)) {
      LightRamp r;
      r.landmark = landmark_ref(spec, i);
      r.angle_deg = rng.uniform(0.0, 360.0);
      r.change = rng.uniform(-0.3, 0.3);
      r.length_px = rng.uniform(1.2, 2.5) * side_px;
      spec.light_ramps.push_back(r);
    }
  }
}

}  // namespace

void add_surroundings(SceneSpec& spec, const SceneTruth& truth, SceneRng& rng, Hardness hardness) {
  pulleys(spec, rng, hardness);
  strips(spec, truth, rng, hardness);
  light(spec, truth, rng, hardness);
  spec.paper.level_variation = rng.uniform(0.03, 0.05);
  spec.paper.level_cell_px = rng.uniform(15.0, 60.0);
  spec.paper.grain = rng.uniform(0.005, 0.02);
}

}  // namespace cdpr::sim::detail
