// Local light on the landmarks: shadow bands (a cable's or a bar's shadow) and lamp ramps.
// Both multiply the scene's light before the optics, like illumination does: they scale the
// landmark and its surroundings alike and leave the edge where the coverage put it.
#include <algorithm>
#include <cmath>

#include "cdpr/core/units.hpp"
#include "render_layers.hpp"

namespace cdpr::sim::detail {

namespace {

void scale_pixel(Canvas& c, int x, int y, double gain) {
  float* p = c.bgr.data() + (static_cast<std::ptrdiff_t>(y) * c.width + x) * 3;
  const auto g = static_cast<float>(gain);
  p[0] *= g;
  p[1] *= g;
  p[2] *= g;
}

// How much of the shadow's darkening falls at distance d (px) from the middle of a span of
// `width` px: 1 inside, 0 outside, linear across the soft edge. A hard edge gets the 1 px ramp
// that a pixel's box filter gives a step, so the shadow's own edge does not alias.
double inside(double d, double width, double softness) {
  const double soft = std::max(softness, 1.0);
  return 1.0 - std::clamp((std::abs(d) - (0.5 * width - 0.5 * soft)) / soft, 0.0, 1.0);
}

// Light factor at signed distance d (px) across the band's middle line and a along it.
double band_light(const ShadowBand& b, double d, double a) {
  double s = inside(d, b.width_px, b.softness_px);
  if (b.length_px > 0) s *= inside(a, b.length_px, b.softness_px);
  return 1.0 - s * (1.0 - b.factor);
}

void apply_band(Canvas& c, const ShadowBand& b, const Eigen::Vector2d& centre) {
  const double a = deg_to_rad(b.angle_deg);
  const Eigen::Vector2d n(-std::sin(a), std::cos(a));
  const double reach = 0.5 * b.width_px + 0.5 * std::max(b.softness_px, 1.0) + 1.0;
  for (int y = 0; y < c.height; ++y) {
    // The pixels of this row within reach of the middle line: d = (p - centre).n - offset.
    const double dy = (y - centre.y()) * n.y() - b.offset_px;
    int x0 = 0, x1 = c.width - 1;
    if (std::abs(n.x()) > 1e-9) {
      const double xa = centre.x() + (-reach - dy) / n.x(), xb = centre.x() + (reach - dy) / n.x();
      x0 = std::max(0, static_cast<int>(std::floor(std::min(xa, xb))));
      x1 = std::min(c.width - 1, static_cast<int>(std::ceil(std::max(xa, xb))));
    } else if (std::abs(dy) > reach) {
      continue;
    }
    for (int x = x0; x <= x1; ++x) {
      const double g = band_light(b, (x - centre.x()) * n.x() + dy, (x - centre.x()) * n.y() - (y - centre.y()) * n.x());
      if (g != 1.0) scale_pixel(c, x, y, g);
    }
  }
}

// The ramp's profile along its direction (t in ramp lengths from the centre): linear over the
// middle length, back to zero over half a length each side, so the field stays local and
// continuous; the same taper across it.
double ramp_along(double t) {
  const double at = std::abs(t);
  if (at <= 0.5) return t;
  return at >= 1.0 ? 0.0 : std::copysign(1.0 - at, t);
}
double ramp_across(double s) {
  const double as = std::abs(s);
  return as <= 0.5 ? 1.0 : std::max(0.0, 2.0 * (1.0 - as));
}

void apply_ramp(Canvas& c, const LightRamp& r, const Eigen::Vector2d& centre) {
  if (!(r.length_px > 0)) return;
  const double a = deg_to_rad(r.angle_deg);
  const Eigen::Vector2d u(std::cos(a), std::sin(a)), v(-u.y(), u.x());
  const double reach = r.length_px * std::sqrt(2.0) + 1.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(centre.x() - reach)));
  const int x1 = std::min(c.width - 1, static_cast<int>(std::ceil(centre.x() + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(centre.y() - reach)));
  const int y1 = std::min(c.height - 1, static_cast<int>(std::ceil(centre.y() + reach)));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d q = Eigen::Vector2d(x, y) - centre;
      const double g = 1.0 + r.change * ramp_along(q.dot(u) / r.length_px) * ramp_across(q.dot(v) / r.length_px);
      if (g != 1.0) scale_pixel(c, x, y, g);
    }
  }
}

const Eigen::Vector2d& centre_of(std::span<const Eigen::Vector2d> centres, int landmark) {
  return landmark == kEffectorLandmark ? centres.back() : centres[static_cast<std::size_t>(landmark)];
}

}  // namespace

void apply_local_light(Canvas& canvas, const SceneSpec& spec, std::span<const Eigen::Vector2d> centres_px) {
  if (centres_px.empty()) return;
  for (const auto& b : spec.shadow_bands) apply_band(canvas, b, centre_of(centres_px, b.landmark));
  for (const auto& r : spec.light_ramps) apply_ramp(canvas, r, centre_of(centres_px, r.landmark));
}

}  // namespace cdpr::sim::detail
