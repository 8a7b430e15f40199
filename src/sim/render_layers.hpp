// Private to the scene renderer: the float canvas and the passes that paint it (background,
// exact-coverage polygons, light, optics, sensor). OpenCV stays inside the .cpp files.
#pragma once

#include <cstdint>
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

/// The green board behind the robot, with a seeded texture.
void paint_background(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed);

/// Composites an opaque polygon over the canvas with its exact area coverage per pixel.
void fill_polygon(Canvas& canvas, CoverageRaster& raster, std::span<const Eigen::Vector2d> polygon_px,
                  const Bgr& colour);

/// Light, defocus, motion blur, vignetting, sensor noise, then 8-bit quantisation.
void develop(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed, Image& out);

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
