// Seeded random scenes for validating the detector on scenes it was not tuned to: every scene
// varies the landmarks' surroundings widely (pulley disks smaller and larger than the landmark's
// diagonal, dark to bright; strips and frame bars 1-15 mm from a side; shadow bands and light
// ramps across a landmark; checker and stripe texture within 5 px of an edge; reddish material;
// textured red paper; the effector turned up to 5 degrees; the effector anywhere in the
// workspace; the background's colour), and adds the trouble its condition names. Every landmark
// is fully inside the image and nothing but the crossing cables of `distractors` covers one.
// The same seed and condition give the same scene (and render_scene() the same bytes).
// Pure computation, any thread. Units as scene.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include <Eigen/Core>

#include "cdpr/sim/scene.hpp"

namespace cdpr::sim {

enum class SceneCondition {
  light_noise,   ///< read noise 1-2 DN, slight defocus (0.5-0.8 px)
  noisy_blur,    ///< noise 3-5 DN, defocus 1-1.6 px, motion blur 0-2 px
  dim_gradient,  ///< light gain 0.45-0.7, a gradient of 0.2-0.4 across the image
  distortion,    ///< lens distortion k1 -0.1..0.1 (intrinsics known)
  tilt,          ///< camera tilted 5-15 degrees, four fixed landmarks (intrinsics known)
  plane_offset,  ///< effector plane 20-60 mm toward the camera (intrinsics known)
  distractors,   ///< red disks, rectangles, specks, and dark cables across the landmarks
  surroundings,  ///< the hardest surroundings: small pulley disks, bars 1-3 mm, texture within 2 px
};

/// Every condition, in declaration order.
const std::array<SceneCondition, 8>& scene_conditions();
/// "light_noise", "noisy_blur", ... (the enumerator's name).
std::string_view condition_name(SceneCondition condition);
/// The condition of a name, or nothing.
std::optional<SceneCondition> condition_from_name(std::string_view name);

struct RandomScene {
  SceneSpec spec;
  Eigen::Vector2d effector_mm = Eigen::Vector2d::Zero();
  SceneCondition condition = SceneCondition::light_noise;
  /// How the frame is to be compressed: quality 70-95, turbojpeg 4:2:0 or 4:2:2, or OpenCV 4:2:0.
  JpegOptions jpeg;
  /// The detector may be given spec.camera (the conditions whose geometry needs it).
  bool intrinsics_known = false;
};

/// The scene of (seed, condition). Always valid for render_scene().
RandomScene random_scene(std::uint64_t seed, SceneCondition condition);

}  // namespace cdpr::sim
