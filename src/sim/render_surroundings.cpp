// What a landmark is seen against, within a few pixels of its edges: strips beside its sides
// (frame bars, textured or reddish parts) and the paper's own texture. Geometry in world mm on
// the landmark's plane; patterns in image pixels (the detector meets them in pixels).
#include <algorithm>
#include <cmath>

#include "render_layers.hpp"

namespace cdpr::sim::detail {

namespace {

// The landmark's own axes (turned with it) and, per side, the outward normal and the direction
// along the side, world mm.
struct SideFrame {
  Eigen::Vector2d normal, along;
};

SideFrame side_frame(const LandmarkPose& lm, int side) {
  const Eigen::Vector2d u(std::cos(lm.rotation_rad), std::sin(lm.rotation_rad));
  const Eigen::Vector2d v(-u.y(), u.x());
  switch (side) {
    case 0: return {-v, u};
    case 1: return {u, v};
    case 2: return {v, u};
    default: return {-u, v};
  }
}

Eigen::Vector3d on_plane(const LandmarkPose& lm, const Eigen::Vector2d& offset) {
  return lm.center_mm + Eigen::Vector3d(offset.x(), offset.y(), 0.0);
}

// SplitMix64's finaliser: a well-mixed hash of a lattice point, the same on every platform.
std::uint64_t mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Uniform in [-1, 1) from a lattice point and a seed.
double lattice(std::uint64_t seed, std::int64_t i, std::int64_t j) {
  const std::uint64_t h = mix(seed + 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(i) +
                              0xC2B2AE3D27D4EB4Full * static_cast<std::uint64_t>(j));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

// Value noise in [-1, 1]: lattice values blended with a C1 smoothstep, so the paper's level
// changes smoothly across the landmark (no steps that look like edges).
double smooth_field(std::uint64_t seed, double x, double y, double cell) {
  const double fx = x / cell, fy = y / cell;
  const double ix = std::floor(fx), iy = std::floor(fy);
  const auto i = static_cast<std::int64_t>(ix), j = static_cast<std::int64_t>(iy);
  auto smooth = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double tx = smooth(fx - ix), ty = smooth(fy - iy);
  const double top = lattice(seed, i, j) + tx * (lattice(seed, i + 1, j) - lattice(seed, i, j));
  const double bottom = lattice(seed, i, j + 1) + tx * (lattice(seed, i + 1, j + 1) - lattice(seed, i, j + 1));
  return top + ty * (bottom - top);
}

// 1 where the pattern takes its second colour, at a point (along, across) in px from the side.
int pattern(StripTexture t, double along, double across, double half_period) {
  const auto i = static_cast<std::int64_t>(std::floor(along / half_period));
  const auto j = static_cast<std::int64_t>(std::floor(across / half_period));
  switch (t) {
    case StripTexture::checker: return static_cast<int>((i + j) & 1);
    case StripTexture::stripes_along: return static_cast<int>(j & 1);
    case StripTexture::stripes_across: return static_cast<int>(i & 1);
    case StripTexture::none: break;
  }
  return 0;
}

}  // namespace

std::vector<Eigen::Vector3d> side_strip_outline(const LandmarkPose& lm, const SideStrip& s) {
  const SideFrame f = side_frame(lm, s.side);
  const double len = s.length_mm > 0 ? s.length_mm : lm.size_mm;
  const double near = 0.5 * lm.size_mm + s.gap_mm, far = near + s.width_mm;
  const double a0 = s.offset_mm - 0.5 * len, a1 = s.offset_mm + 0.5 * len;
  return {on_plane(lm, near * f.normal + a0 * f.along), on_plane(lm, near * f.normal + a1 * f.along),
          on_plane(lm, far * f.normal + a1 * f.along), on_plane(lm, far * f.normal + a0 * f.along)};
}

StripShade::StripShade(const CameraModel& cam, const LandmarkPose& lm, const SideStrip& strip) : strip_(strip) {
  // The pattern's axes are the side's image direction and its perpendicular, from the middle
  // of the side, so "across" counts pixels outward from the landmark's edge.
  const SideFrame f = side_frame(lm, strip.side);
  const Eigen::Vector2d mid = 0.5 * lm.size_mm * f.normal + strip.offset_mm * f.along;
  origin_px_ = cam.project(on_plane(lm, mid));
  along_ = (cam.project(on_plane(lm, mid + f.along)) - origin_px_).normalized();
  across_ = Eigen::Vector2d(-along_.y(), along_.x());
  if ((cam.project(on_plane(lm, mid + f.normal)) - origin_px_).dot(across_) < 0) across_ = -across_;
}

Bgr StripShade::operator()(int x, int y) const {
  if (strip_.texture == StripTexture::none) return strip_.colour;
  const double half = 0.5 * std::max(strip_.texture_period_px, 0.5);
  int hits = 0;
  for (int sy = 0; sy < 4; ++sy) {
    for (int sx = 0; sx < 4; ++sx) {
      const Eigen::Vector2d q(x - 0.375 + 0.25 * sx - origin_px_.x(), y - 0.375 + 0.25 * sy - origin_px_.y());
      hits += pattern(strip_.texture, q.dot(along_), q.dot(across_), half);
    }
  }
  const double w = hits / 16.0;
  const Bgr& a = strip_.colour;
  const Bgr& b = strip_.texture_colour;
  return {a.b + w * (b.b - a.b), a.g + w * (b.g - a.g), a.r + w * (b.r - a.r)};
}

double PaperShade::gain(int x, int y) const {
  double g = 1.0;
  if (paper_.level_variation != 0.0) {
    g += paper_.level_variation * smooth_field(seed_, x, y, std::max(paper_.level_cell_px, 1.0));
  }
  if (paper_.grain != 0.0) g += paper_.grain * lattice(seed_ ^ 0x6A09E667F3BCC909ull, x, y);
  return g;
}

}  // namespace cdpr::sim::detail
