// The scan solids' outlines: dense counter-clockwise polylines built from lines and arcs, so the
// renderer's ray casting and the truth both use one outline that is the true one to < 1e-4 mm.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "cdpr/sim/scan_render.hpp"

namespace cdpr::sim {

namespace {

constexpr double kChordMm = 0.02;
using V = Eigen::Vector2d;

// Appends the straight edge a -> b (a included, b excluded) in chords of at most kChordMm.
void add_line(std::vector<V>& out, const V& a, const V& b) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / kChordMm)));
  for (int i = 0; i < n; ++i) out.push_back(a + (b - a) * (static_cast<double>(i) / n));
}

// Appends a counter-clockwise arc about `c` from angle a0 to a1 (a1 > a0; a0 included).
void add_arc(std::vector<V>& out, const V& c, double r, double a0, double a1) {
  const int n = std::max(1, static_cast<int>(std::ceil(r * (a1 - a0) / kChordMm)));
  for (int i = 0; i < n; ++i) {
    const double a = a0 + (a1 - a0) * (static_cast<double>(i) / n);
    out.push_back(c + r * V(std::cos(a), std::sin(a)));
  }
}

struct ConnectorDims {
  double hw, hh, r, c, nx0, nx1, nd;
};

ConnectorDims dims(const ScanSolid& s, double z) {
  const double inset = z >= s.step_z_mm ? s.step_inset_mm : 0.0;
  // The notch sits off the centre so that the section has no symmetry a fit could lean on.
  const double nx = 0.15 * s.width_mm;
  return {0.5 * s.width_mm - inset, 0.5 * s.height_mm - inset, s.corner_radius_mm, s.chamfer_mm,
          nx - 0.5 * s.notch_width_mm, nx + 0.5 * s.notch_width_mm, s.notch_depth_mm};
}

std::vector<V> connector_section(const ScanSolid& s, double z) {
  const ConnectorDims d = dims(s, z);
  constexpr double kPi = std::numbers::pi;
  std::vector<V> o;
  // Counter-clockwise from the bottom-left rounded corner.
  add_arc(o, {-d.hw + d.r, -d.hh + d.r}, d.r, kPi, 1.5 * kPi);
  add_line(o, {-d.hw + d.r, -d.hh}, {d.hw - d.c, -d.hh});
  add_line(o, {d.hw - d.c, -d.hh}, {d.hw, -d.hh + d.c});  // chamfer
  add_line(o, {d.hw, -d.hh + d.c}, {d.hw, d.hh - d.r});
  add_arc(o, {d.hw - d.r, d.hh - d.r}, d.r, 0.0, 0.5 * kPi);
  add_line(o, {d.hw - d.r, d.hh}, {d.nx1, d.hh});
  add_line(o, {d.nx1, d.hh}, {d.nx1, d.hh - d.nd});  // key notch
  add_line(o, {d.nx1, d.hh - d.nd}, {d.nx0, d.hh - d.nd});
  add_line(o, {d.nx0, d.hh - d.nd}, {d.nx0, d.hh});
  add_line(o, {d.nx0, d.hh}, {-d.hw + d.c, d.hh});
  add_line(o, {-d.hw + d.c, d.hh}, {-d.hw, d.hh - d.c});  // chamfer
  add_line(o, {-d.hw, d.hh - d.c}, {-d.hw, -d.hh + d.r});
  return o;
}

double area(const std::vector<V>& p) {
  double a = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const V& u = p[i];
    const V& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

}  // namespace

std::vector<Eigen::Vector2d> ScanSolid::section(double z_mm) const {
  if (kind == Kind::connector) return connector_section(*this, z_mm);
  std::vector<V> o;
  add_arc(o, V::Zero(), radius_mm, 0.0, 2.0 * std::numbers::pi);
  return o;
}

std::vector<Eigen::Vector2d> ScanSolid::corners(double z_mm) const {
  if (kind != Kind::connector) return {};
  const ConnectorDims d = dims(*this, z_mm);
  return {{d.hw - d.c, -d.hh}, {d.hw, -d.hh + d.c},          {d.nx1, d.hh},
          {d.nx1, d.hh - d.nd}, {d.nx0, d.hh - d.nd},        {d.nx0, d.hh},
          {-d.hw + d.c, d.hh},  {-d.hw, d.hh - d.c}};
}

double ScanSolid::volume_mm3() const {
  if (kind == Kind::cylinder) return std::numbers::pi * radius_mm * radius_mm * length_mm;
  const double z_step = std::clamp(step_z_mm, 0.0, length_mm);
  return area(section(0.0)) * z_step + area(section(length_mm)) * (length_mm - z_step);
}

}  // namespace cdpr::sim
