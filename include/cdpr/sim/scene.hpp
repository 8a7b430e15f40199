// The scene renderer: a synthetic webcam frame of the robot (green textured background, frame
// bars, pulleys, cables, platform, red square landmarks, optional distractors) through a camera
// model with lens distortion and tilt, with blur, vignetting, light gradient and sensor noise,
// and the exact ground truth of every landmark (corners and centre in pixels). Optional
// surroundings change what a landmark's edges are seen against within a few pixels (per-pulley
// disks, strips beside a side, shadow bands, light ramps, textured paper, a turned effector);
// random_scene.hpp draws them at random.
// Landmark edges are rendered with exact area coverage (scene_raster.hpp), so the truth holds to
// ~1e-6 px before blur and noise. Everything random is drawn from SceneSpec::seed: the same spec
// and pose give the same bytes. Pure computation, no I/O; any thread (one render per call).
// Units: world mm (DESIGN.md world frame), pixels in OpenCV's convention, colours as linear
// 0..255 BGR sensor values before noise.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/sim/camera_model.hpp"

namespace cdpr::sim {

/// An 8-bit BGR image, rows packed: bgr[(y * width + x) * 3 + channel].
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> bgr;
};

/// A linear sensor colour, 0..255 per channel.
struct Bgr {
  double b = 0, g = 0, r = 0;
};

/// A red square fixed to the frame, centred at center_mm on the plane z = 0.
struct SceneLandmark {
  std::string name;
  double size_mm = 80.0;
  Eigen::Vector2d center_mm = Eigen::Vector2d::Zero();
};

/// Red things that are not landmarks, and dark cables across the landmarks. Placed at random
/// (from the seed) on the pulley plane, away from the landmarks.
struct DistractorSpec {
  int disks = 0;            ///< red disks, 40..110 mm diameter
  int rectangles = 0;       ///< red rectangles, aspect 1.6..2.6, turned up to 30 degrees
  int specks = 0;           ///< red specks, 2..6 mm
  bool crossing_cables = false;  ///< one dark cable a few px wide across every landmark
  double crossing_cable_width_mm = 4.0;
};

/// The effector in SceneSpec's landmark-relative surroundings (any other value indexes
/// fixed_landmarks).
inline constexpr int kEffectorLandmark = -1;

/// Pattern on a SideStrip, in image pixels along and across the landmark side.
enum class StripTexture { none, checker, stripes_along, stripes_across };

/// Material right beside one side of a landmark, in the landmark's plane and behind it: a frame
/// bar a few mm from the side, a textured part, a reddish part (orange, wood, pink). It is what a
/// real landmark's edge is seen against, so the detector's edge model meets it within a few px.
/// Sides are in the landmark's own frame (they turn with a rotated effector).
struct SideStrip {
  int landmark = 0;        ///< index into fixed_landmarks, or kEffectorLandmark
  int side = 0;            ///< 0 top (-y), 1 right (+x), 2 bottom (+y), 3 left (-x)
  double gap_mm = 5.0;     ///< from the side to the strip's near edge (negative: under the landmark)
  double width_mm = 20.0;  ///< outward from the near edge
  double length_mm = 0.0;  ///< along the side (0: the landmark's side length)
  double offset_mm = 0.0;  ///< of the strip's middle along the side, from the side's middle
  Bgr colour{150, 146, 142};
  StripTexture texture = StripTexture::none;
  double texture_period_px = 4.0;      ///< full period of the pattern (two cells)
  Bgr texture_colour{30, 30, 32};      ///< the second colour of the pattern
};

/// A band of reduced light (a cable's or a bar's shadow) across a landmark, in the image: its
/// middle line passes offset_px from the landmark's image centre at angle_deg (0 = along +x).
struct ShadowBand {
  int landmark = 0;          ///< index into fixed_landmarks, or kEffectorLandmark
  double angle_deg = 0.0;
  double offset_px = 0.0;
  double width_px = 10.0;
  double factor = 0.7;       ///< light inside the band (1 = no shadow)
  double softness_px = 0.0;  ///< width of the linear ramp at each edge (0 = a hard edge)
  /// Along the band, centred where it passes closest to the landmark's centre; its ends have the
  /// same soft edge. 0: across the whole image.
  double length_px = 0.0;
};

/// A local multiplicative light ramp across a landmark (a lamp's fall-off): the gain goes
/// linearly from 1 - change / 2 to 1 + change / 2 over length_px along angle_deg, through the
/// landmark's image centre, and stays at the end values beyond.
struct LightRamp {
  int landmark = 0;  ///< index into fixed_landmarks, or kEffectorLandmark
  double angle_deg = 0.0;
  double change = 0.2;
  double length_px = 120.0;
};

/// The landmark paper's own look: its colour times (1 + level * smooth field + grain * fine
/// noise), both fields in [-1, 1] and fixed to the image pixels. Coverage stays exact: the
/// modulation multiplies the colour inside, never the edge.
struct PaperTexture {
  double level_variation = 0.0;  ///< amplitude of the smooth field (0.05: a 5 % level variation)
  double level_cell_px = 40.0;   ///< size of the smooth field's cells
  double grain = 0.0;            ///< amplitude of the per-pixel grain
};

struct SceneSpec {
  CameraIntrinsics camera;
  CameraPlacement placement;
  /// Pulley centres (cable exit points), world mm, upper-left, upper-right, lower-right, lower-left.
  std::array<Eigen::Vector2d, 4> pulleys_mm{Eigen::Vector2d(0, 0), Eigen::Vector2d(940, 0),
                                            Eigen::Vector2d(940, 900), Eigen::Vector2d(0, 900)};
  std::vector<SceneLandmark> fixed_landmarks{{"pulley_ul", 80.0, Eigen::Vector2d(0, 0)},
                                             {"pulley_ur", 80.0, Eigen::Vector2d(940, 0)}};
  double effector_size_mm = 111.0;
  /// z of the effector (landmark, platform and cable meeting point); negative = toward the camera.
  double effector_plane_offset_mm = 0.0;
  double platform_size_mm = 150.0;
  double pulley_diameter_mm = 120.0;
  double cable_diameter_mm = 6.0;
  /// Outer frame (aluminium bars) around the pulleys, world mm, and the bar width.
  Eigen::Vector2d frame_min_mm{-30.0, -50.0};
  Eigen::Vector2d frame_max_mm{970.0, 950.0};
  double frame_bar_mm = 40.0;
  bool draw_cables = true;

  Bgr landmark_colour{42, 38, 196};   ///< matte red paper
  Bgr background_colour{68, 132, 58};  ///< green board
  double background_texture = 0.10;   ///< relative amplitude of the board's texture
  Bgr frame_colour{150, 146, 142};
  Bgr pulley_colour{52, 50, 48};
  Bgr cable_colour{96, 96, 100};
  Bgr platform_colour{196, 198, 200};
  Bgr crossing_cable_colour{30, 30, 32};
  DistractorSpec distractors;

  // Surroundings of the landmarks (all off by default: the renders of the frame set stay as
  // they are). Drawn behind the landmarks, so they never cover one.
  /// Per-pulley disk diameter and colour (pulleys_mm order); unset: pulley_diameter_mm, pulley_colour.
  std::array<std::optional<double>, 4> pulley_diameters_mm{};
  std::array<std::optional<Bgr>, 4> pulley_colours{};
  std::vector<SideStrip> side_strips;
  std::vector<ShadowBand> shadow_bands;
  std::vector<LightRamp> light_ramps;
  PaperTexture paper;
  /// The effector (platform and landmark) turned about its centre in its plane, degrees
  /// (positive turns world +x toward world +y).
  double effector_rotation_deg = 0.0;

  // Light and optics (applied in this order: light, blur, vignetting).
  double light_gain = 1.0;              ///< overall illumination
  double light_gradient = 0.0;          ///< illumination falls by this fraction across the image
  double light_gradient_angle_deg = 0;  ///< direction the light falls toward (0 = +x, 90 = +y)
  double defocus_sigma_px = 0.0;        ///< Gaussian defocus
  double motion_blur_px = 0.0;          ///< length of a straight, centred motion blur
  double motion_blur_angle_deg = 0.0;
  double vignetting = 0.0;              ///< fraction of light lost in the image corners
  // Sensor: noise sigma^2 = read^2 + shot * value (DN).
  double read_noise_dn = 0.0;
  double shot_noise_dn = 0.0;

  std::uint64_t seed = 1;
};

struct LandmarkTruth {
  std::string name;
  double size_mm = 0;
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
  /// Top-left, top-right, bottom-right, bottom-left in the image.
  std::array<Eigen::Vector2d, 4> corners_px{};
};

struct DistractorTruth {
  std::string kind;  ///< "disk" | "rectangle" | "speck"
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
};

struct SceneTruth {
  Eigen::Vector2d effector_mm = Eigen::Vector2d::Zero();
  /// The fixed landmarks in SceneSpec order, then the effector ("effector").
  std::vector<LandmarkTruth> landmarks;
  std::vector<DistractorTruth> distractors;
};

struct RenderedFrame {
  Image image;
  SceneTruth truth;
};

/// Ground truth alone (cheap): where every landmark and distractor is for this pose.
Result<SceneTruth> scene_truth(const SceneSpec& spec, const Eigen::Vector2d& effector_mm);

/// Renders the frame (before compression). Errors: invalid camera, a landmark behind the camera
/// or outside the image, non-finite numbers.
Result<RenderedFrame> render_scene(const SceneSpec& spec, const Eigen::Vector2d& effector_mm);

/// The memory a render works in (about 100 MB of float planes at 1080p), kept between renders:
/// fresh memory costs a page fault per 4 KB, which on a virtual machine is most of a render's
/// time. Keep one per thread when rendering many frames. Move-only.
class RenderScratch {
 public:
  RenderScratch();
  ~RenderScratch();
  RenderScratch(RenderScratch&&) noexcept;
  RenderScratch& operator=(RenderScratch&&) noexcept;
  struct Buffers;  ///< private to the renderer
  Buffers& buffers() { return *buffers_; }

 private:
  std::unique_ptr<Buffers> buffers_;
};

/// render_scene() in reused memory: the same bytes, faster when called many times.
Result<RenderedFrame> render_scene(const SceneSpec& spec, const Eigen::Vector2d& effector_mm, RenderScratch& scratch);

/// JPEG bytes with 4:2:0 chroma subsampling (libjpeg's default) at quality 1..100, through
/// OpenCV with optimised Huffman tables.
Result<std::vector<std::uint8_t>> encode_jpeg(const Image& image, int quality);

/// How a frame is compressed: the encoder a webcam or a recording tool would use.
struct JpegOptions {
  enum class Encoder { turbojpeg, opencv };
  int quality = 85;      ///< 1..100
  int subsampling = 420;  ///< 420 or 422 (4:2:2 needs turbojpeg, or OpenCV >= 4.7)
  Encoder encoder = Encoder::opencv;
};
/// JPEG bytes as the options say (turbojpeg: standard Huffman tables, as webcams send).
Result<std::vector<std::uint8_t>> encode_jpeg(const Image& image, const JpegOptions& options);
/// PNG bytes (lossless).
Result<std::vector<std::uint8_t>> encode_png(const Image& image);

}  // namespace cdpr::sim
