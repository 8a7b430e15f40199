// The recorded frame set (data/frames/): which scenes it holds, and the text of its truth file
// and per-category configs, so `cdpr sim record-frames` and the tests that guard the stored set
// against drift produce the same thing from one definition. Categories: clean, noisy,
// distortion, tilt, distractors, dim, parallax (issue 3), and `random`: seeded random scenes
// (random_scene.hpp) of every condition in turn, each with its own config, intrinsics where the
// condition gives them, and its own JPEG encoder and quality (issue 10). Pure computation (any
// thread) except the two writers at the end.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cdpr/core/result.hpp"
#include "cdpr/sim/scene.hpp"

namespace cdpr::sim {

inline constexpr std::uint64_t kFrameSetSeed = 2026;
inline constexpr int kFramesPerCategory = 5;
/// The random category: kRandomFrames scenes from seeds kRandomSeedBase + i (the conditions in
/// turn), seeds the random-scene test (1000-1037) does not use.
inline constexpr int kRandomFrames = 10;
inline constexpr std::uint64_t kRandomSeedBase = 5000;
inline constexpr const char* kRandomCategory = "random";

struct FrameSetEntry {
  std::string category;
  int index = 0;
  std::string image;   ///< "<category>_<NN>.jpg"
  std::string config;  ///< "<category>.yaml" ("random_<NN>.yaml": one per random scene)
  SceneSpec spec;
  Eigen::Vector2d effector_mm = Eigen::Vector2d::Zero();
  int jpeg_quality = 85;
  /// Random scenes: their encoder and subsampling (else turbojpeg-free encode_jpeg(quality)),
  /// their condition and the intrinsics file their config names ("" if none).
  std::optional<JpegOptions> jpeg{};
  std::string condition{};
  std::string intrinsics_file{};
};

/// The categories, in file order.
const std::vector<std::string>& frame_set_categories();

/// The scene of one category (camera, optics, distractors) for frame `index`, seeded.
Result<SceneSpec> category_spec(const std::string& category, int index, std::uint64_t seed = kFrameSetSeed);
/// JPEG quality of a category (85 unless it says otherwise).
int category_jpeg_quality(const std::string& category);

/// Every frame of the set: categories in order, `per_category` frames each, effector positions
/// spread over the workspace; then the kRandomFrames random scenes.
Result<std::vector<FrameSetEntry>> frame_set(int per_category = kFramesPerCategory, std::uint64_t seed = kFrameSetSeed);

/// One line of truth.jsonl (no trailing newline).
std::string truth_json_line(const FrameSetEntry& entry, const SceneTruth& truth);

/// The complete cdpr config of a category (loadable by cdpr::load_config).
std::string category_config_yaml(const std::string& category, const SceneSpec& spec);
/// The intrinsics file a category's config points to ("" if it gives none).
std::string category_intrinsics_file(const std::string& category);
/// The complete cdpr config of any entry (a category's, or a random scene's own).
std::string entry_config_yaml(const FrameSetEntry& entry);

/// Writes intrinsics in OpenCV's FileStorage YAML layout (camera_matrix, distortion_coefficients,
/// image_width, image_height). File I/O: edge code.
Result<void> write_intrinsics_yaml(const std::string& path, const CameraIntrinsics& intrinsics);

/// Renders and writes the whole set into `dir` (created if missing): the JPEG frames,
/// truth.jsonl, <category>.yaml and the intrinsics files. `progress` (may be empty) hears each
/// file written. File I/O: edge code (`cdpr sim record-frames`).
Result<void> write_frame_set(const std::string& dir, int per_category = kFramesPerCategory,
                             std::uint64_t seed = kFrameSetSeed,
                             const std::function<void(const std::string& file, std::size_t bytes)>& progress = {});

}  // namespace cdpr::sim
