// Private to the random scene generator: the draws it is made of, each from the scene's own
// SceneRng so a seed gives the same scene everywhere.
#pragma once

#include "cdpr/sim/random_scene.hpp"
#include "render_layers.hpp"

namespace cdpr::sim::detail {

/// A colour around (b, g, r), each channel scaled by the same factor in [1 - spread, 1 + spread]
/// and then by its own in [1 - tint, 1 + tint].
Bgr vary(SceneRng& rng, const Bgr& base, double spread, double tint = 0.05);
/// A grey level with a slight tint.
Bgr grey(SceneRng& rng, double lo, double hi);
/// Orange, wood or pink: the reddish materials an excess-red detector can mistake for paper.
Bgr reddish(SceneRng& rng);
/// True with probability p.
bool chance(SceneRng& rng, double p);
/// An integer in [lo, hi].
int pick(SceneRng& rng, int lo, int hi);

/// How hard the surroundings are: `any` draws the wide ranges every condition gets, `hardest`
/// those of SceneCondition::surroundings.
enum class Hardness { any, hardest };

/// Pulley disks, strips beside every landmark, shadows, ramps, paper texture, platform, for a
/// scene whose landmarks are where `truth` says (pixels per mm taken from it).
void add_surroundings(SceneSpec& spec, const SceneTruth& truth, SceneRng& rng, Hardness hardness);

}  // namespace cdpr::sim::detail
