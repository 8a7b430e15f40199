// Private to the scene renderer: the float canvas and the passes that paint it (background,
// exact-coverage polygons, light, optics, sensor). OpenCV stays inside the .cpp files.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/scene_raster.hpp"

namespace cdpr::sim::detail {

/// A closed world polygon in pixels. Perspective keeps straight lines straight, so without lens
/// distortion the corners suffice; with it, edges are cut into pieces of about 1 px so the
/// polygon follows the curved image of each edge to ~1e-5 px. Fails on a point behind the camera.
Result<void> project_outline(const CameraModel& cam, const std::vector<Eigen::Vector3d>& world,
                             std::vector<Eigen::Vector2d>& out);

/// Linear BGR sensor values (0..255 scale), rows packed.
struct Canvas {
  int width = 0;
  int height = 0;
  std::vector<float> bgr;
};

/// The OpenCV planes the whole-image passes work in (texture fields, noise), kept between
/// renders by a RenderScratch; defined in render_effects.cpp.
struct EffectsScratch;
struct EffectsScratchDeleter {
  void operator()(EffectsScratch* s) const;
};
using EffectsScratchPtr = std::unique_ptr<EffectsScratch, EffectsScratchDeleter>;
EffectsScratchPtr make_effects_scratch();

/// The green board behind the robot, with a seeded texture. `scratch` (may be null) lends the
/// planes; the pixels are the same either way.
void paint_background(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed, EffectsScratch* scratch = nullptr);

/// Composites an opaque polygon over the canvas with its exact area coverage per pixel.
void fill_polygon(Canvas& canvas, CoverageRaster& raster, std::span<const Eigen::Vector2d> polygon_px,
                  const Bgr& colour);

/// As fill_polygon, with a colour per pixel: shade(x, y) -> Bgr (texture, paper). The coverage
/// is the same exact one; only the colour composited over the canvas varies.
template <class Shade>
void fill_polygon_shaded(Canvas& canvas, CoverageRaster& raster, std::span<const Eigen::Vector2d> polygon_px,
                         Shade&& shade) {
  raster.rasterize(polygon_px, canvas.width, canvas.height);
  for (int r = 0; r < raster.rows(); ++r) {
    const int y = raster.y0() + r;
    float* row = canvas.bgr.data() + (static_cast<std::ptrdiff_t>(y) * canvas.width + raster.x0()) * 3;
    for (int c = 0; c < raster.cols(); ++c) {
      const float a = static_cast<float>(raster.at(c, r));
      if (a <= 0.0f) continue;
      const Bgr colour = shade(raster.x0() + c, y);
      float* p = row + 3 * c;
      p[0] += a * (static_cast<float>(colour.b) - p[0]);
      p[1] += a * (static_cast<float>(colour.g) - p[1]);
      p[2] += a * (static_cast<float>(colour.r) - p[2]);
    }
  }
}

/// Where a landmark is, for the surroundings placed against it.
struct LandmarkPose {
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();
  double size_mm = 0;
  double rotation_rad = 0;  ///< in its plane, about its centre
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
};

/// The world outline (the landmark's plane) of a strip beside a landmark side.
std::vector<Eigen::Vector3d> side_strip_outline(const LandmarkPose& lm, const SideStrip& strip);

/// The colour of a strip at a pixel: its colour, or its pattern (4 x 4 samples per pixel) laid
/// out in the image along and across the landmark side.
class StripShade {
 public:
  StripShade(const CameraModel& cam, const LandmarkPose& lm, const SideStrip& strip);
  Bgr operator()(int x, int y) const;

 private:
  SideStrip strip_;
  Eigen::Vector2d origin_px_, along_, across_;
};

/// The paper's gain at a pixel: 1 + level * smooth field + grain * fine noise (PaperTexture).
class PaperShade {
 public:
  PaperShade(const PaperTexture& paper, const Bgr& colour, std::uint64_t seed)
      : paper_(paper), colour_(colour), seed_(seed) {}
  double gain(int x, int y) const;
  Bgr operator()(int x, int y) const {
    const double g = gain(x, y);
    return {colour_.b * g, colour_.g * g, colour_.r * g};
  }

 private:
  PaperTexture paper_;
  Bgr colour_;
  std::uint64_t seed_;
};

/// Shadow bands and light ramps (SceneSpec), multiplied into the canvas. centres_px: the
/// landmarks' image centres, fixed landmarks in order, then the effector.
void apply_local_light(Canvas& canvas, const SceneSpec& spec, std::span<const Eigen::Vector2d> centres_px);

/// Light, defocus, motion blur, vignetting, sensor noise, then 8-bit quantisation.
void develop(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed, Image& out, EffectsScratch* scratch = nullptr);

/// A small deterministic generator (SplitMix64): the same sequence on every platform.
class SceneRng {
 public:
  explicit SceneRng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t state_;
};

}  // namespace cdpr::sim::detail
