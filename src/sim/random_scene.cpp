// The random scene generator (random_scene.hpp): camera, optics and pose per condition, then the
// surroundings (random_surroundings.cpp) against the landmarks where they landed.
#include "cdpr/sim/random_scene.hpp"

#include <algorithm>
#include <cmath>

#include "cdpr/core/units.hpp"
#include "random_parts.hpp"

namespace cdpr::sim {

using detail::chance;
using detail::SceneRng;

namespace {

constexpr std::array<std::string_view, 8> kNames{"light_noise", "noisy_blur",
                                                 "dim_gradient", "distortion", "tilt", "plane_offset", "distractors",
                                                 "surroundings"};

bool needs_intrinsics(SceneCondition c) {
  return c == SceneCondition::distortion || c == SceneCondition::tilt || c == SceneCondition::plane_offset;
}

// The camera as data/frames sets it up by hand (never centred or at a round distance), with a
// lens of its own: focal length and principal point a little off the nominal.
void camera(SceneSpec& s, SceneRng& rng, SceneCondition c) {
  s.placement.target_mm = Eigen::Vector3d(470.0 + rng.uniform(-15.0, 15.0), 450.0 + rng.uniform(-15.0, 15.0), 0.0);
  s.placement.distance_mm = 1450.0 + rng.uniform(-20.0, 20.0);
  s.camera.fx_px = rng.uniform(1420.0, 1480.0);
  // Without intrinsics the detector takes the pixels as square (similarity); a webcam's fx and fy
  // differ by a few 0.1 %, which only the conditions that give the intrinsics model.
  const double aspect = rng.uniform(0.997, 1.003);
  s.camera.fy_px = s.camera.fx_px * (needs_intrinsics(c) ? aspect : 1.0);
  s.camera.cx_px = 959.5 + rng.uniform(-10.0, 10.0);
  s.camera.cy_px = 539.5 + rng.uniform(-8.0, 8.0);
  if (c == SceneCondition::distortion) {
    s.camera.distortion = {rng.uniform(-0.1, 0.1), rng.uniform(-0.03, 0.07), rng.uniform(-0.001, 0.001),
                           rng.uniform(-0.001, 0.001), rng.uniform(-0.012, 0.012)};
  } else if (c == SceneCondition::tilt) {
    // 5-15 degrees off fronto-parallel in any direction; farther away and aimed a little high,
    // as data/frames' tilt category, so the four pulley landmarks stay in the image.
    const double tilt = rng.uniform(5.0, 15.0), dir = rng.uniform(0.0, 2.0 * kPi);
    s.placement.tilt_x_deg = tilt * std::cos(dir);
    s.placement.tilt_y_deg = tilt * std::sin(dir);
    s.placement.roll_deg = rng.uniform(-2.0, 2.0);
    s.placement.target_mm.y() = 430.0 + 0.3 * (s.placement.target_mm.y() - 450.0);
    s.placement.distance_mm += rng.uniform(60.0, 140.0);
    s.fixed_landmarks.push_back({"pulley_lr", 80.0, s.pulleys_mm[2]});
    s.fixed_landmarks.push_back({"pulley_ll", 80.0, s.pulleys_mm[3]});
  }
}

void optics(SceneSpec& s, SceneRng& rng, SceneCondition c) {
  // Every camera has a little noise and is a little soft; the conditions add their own trouble.
  s.read_noise_dn = rng.uniform(0.6, 1.0);
  s.shot_noise_dn = 0.02;
  s.defocus_sigma_px = rng.uniform(0.3, 0.6);
  switch (c) {
    case SceneCondition::light_noise:
      s.read_noise_dn = rng.uniform(1.0, 2.0);
      s.shot_noise_dn = rng.uniform(0.02, 0.06);
      s.defocus_sigma_px = rng.uniform(0.5, 0.8);
      break;
    case SceneCondition::noisy_blur:
      s.read_noise_dn = rng.uniform(3.0, 5.0);
      s.shot_noise_dn = rng.uniform(0.1, 0.2);
      s.defocus_sigma_px = rng.uniform(1.0, 1.6);
      s.motion_blur_px = rng.uniform(0.0, 2.0);
      s.motion_blur_angle_deg = rng.uniform(0.0, 180.0);
      s.vignetting = rng.uniform(0.0, 0.12);
      break;
    case SceneCondition::dim_gradient:
      s.light_gain = rng.uniform(0.45, 0.7);
      s.light_gradient = rng.uniform(0.2, 0.4);
      s.light_gradient_angle_deg = rng.uniform(0.0, 360.0);
      s.vignetting = rng.uniform(0.05, 0.15);
      s.read_noise_dn = 1.5;
      s.shot_noise_dn = 0.15;
      break;
    case SceneCondition::plane_offset: s.effector_plane_offset_mm = rng.uniform(-60.0, -20.0); break;
    case SceneCondition::distractors:
      s.distractors.disks = detail::pick(rng, 1, 4);
      s.distractors.rectangles = detail::pick(rng, 1, 4);
      s.distractors.specks = detail::pick(rng, 4, 15);
      s.distractors.crossing_cables = true;
      s.distractors.crossing_cable_width_mm = rng.uniform(3.0, 5.0);
      break;
    default: break;
  }
}

// The robot's own materials and the board behind it.
void materials(SceneSpec& s, SceneRng& rng) {
  // BGR: green board, grey wall, white wall, dark cloth, blue board. Nothing reddish: a red
  // board behind the whole robot leaves an excess-red detector nothing to find, while the
  // reddish materials near a landmark (strips, disks) are the local trouble asked for.
  static constexpr std::array<Bgr, 5> boards{Bgr{68, 132, 58}, Bgr{112, 112, 110}, Bgr{178, 182, 180},
                                             Bgr{40, 42, 44}, Bgr{140, 100, 55}};
  s.background_colour = detail::vary(rng, boards[rng.next() % boards.size()], 0.15, 0.02);
  s.background_texture = rng.uniform(0.04, 0.15);
  s.frame_colour = chance(rng, 0.7) ? detail::grey(rng, 110, 200) : detail::grey(rng, 35, 70);
  s.frame_bar_mm = rng.uniform(25.0, 45.0);
  s.cable_colour = detail::grey(rng, 60, 170);
  s.platform_colour = chance(rng, 0.7) ? detail::grey(rng, 120, 215) : detail::grey(rng, 40, 90);
  s.landmark_colour = detail::vary(rng, s.landmark_colour, 0.08, 0.05);
}

bool well_inside(const SceneSpec& s, const SceneTruth& t) {
  // Room for the blur and a detector's edge window beyond the corners.
  constexpr double margin = 12.0;
  for (const auto& l : t.landmarks) {
    for (const auto& c : l.corners_px) {
      if (c.x() < margin || c.y() < margin || c.x() > s.camera.width_px - 1 - margin ||
          c.y() > s.camera.height_px - 1 - margin) {
        return false;
      }
    }
  }
  return true;
}

// One attempt: everything but the surroundings, then the surroundings if the landmarks landed
// well inside the image.
std::optional<RandomScene> attempt(SceneRng& rng, std::uint64_t seed, SceneCondition c, bool at_home) {
  RandomScene r;
  r.condition = c;
  r.intrinsics_known = needs_intrinsics(c);
  r.spec.seed = seed;
  camera(r.spec, rng, c);
  optics(r.spec, rng, c);
  materials(r.spec, rng);
  const bool hard = c == SceneCondition::surroundings;
  // The platform's rim shows 2-40 mm beyond the landmark's sides (2-20 mm in the hardest), an
  // edge of its own right beside the landmark's.
  r.spec.platform_size_mm = hard ? rng.uniform(115.0, 150.0) : rng.uniform(115.0, 190.0);
  r.spec.effector_rotation_deg = rng.uniform(-5.0, 5.0);
  r.effector_mm = at_home ? Eigen::Vector2d(470.0, 450.0)
                          : Eigen::Vector2d(rng.uniform(150.0, 790.0), rng.uniform(150.0, 750.0));
  // The turbojpeg path is what the daemon's webcam sends (4:2:0 or 4:2:2); OpenCV 4.6 only 4:2:0.
  r.jpeg.quality = detail::pick(rng, 70, 95);
  r.jpeg.encoder = chance(rng, 0.5) ? JpegOptions::Encoder::turbojpeg : JpegOptions::Encoder::opencv;
  r.jpeg.subsampling = r.jpeg.encoder == JpegOptions::Encoder::turbojpeg && chance(rng, 0.5) ? 422 : 420;
  const auto truth = scene_truth(r.spec, r.effector_mm);
  if (!truth || !well_inside(r.spec, *truth)) return std::nullopt;
  detail::add_surroundings(r.spec, *truth, rng, hard ? detail::Hardness::hardest : detail::Hardness::any);
  return r;
}

}  // namespace

const std::array<SceneCondition, 8>& scene_conditions() {
  static constexpr std::array<SceneCondition, 8> all{
      SceneCondition::light_noise, SceneCondition::noisy_blur,   SceneCondition::dim_gradient,
      SceneCondition::distortion,  SceneCondition::tilt,         SceneCondition::plane_offset,
      SceneCondition::distractors, SceneCondition::surroundings};
  return all;
}

std::string_view condition_name(SceneCondition c) {
  const auto i = static_cast<std::size_t>(c);
  return i < kNames.size() ? kNames[i] : std::string_view("unknown");
}

std::optional<SceneCondition> condition_from_name(std::string_view name) {
  for (SceneCondition c : scene_conditions()) {
    if (condition_name(c) == name) return c;
  }
  return std::nullopt;
}

RandomScene random_scene(std::uint64_t seed, SceneCondition condition) {
  const std::uint64_t scene_seed = seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(condition) * 0x1F123BB5ull + 1;
  SceneRng rng(scene_seed ^ 0x5EED5CE7Eull);
  for (int i = 0; i < 64; ++i) {
    if (auto r = attempt(rng, scene_seed, condition, false)) return std::move(*r);
  }
  // Not met in practice (ManySeedsGiveValidScenesQuickly); at home the effector is far from
  // every image border, so a few more draws of the camera find a scene.
  for (;;) {
    if (auto r = attempt(rng, scene_seed, condition, true)) return std::move(*r);
  }
}

}  // namespace cdpr::sim
