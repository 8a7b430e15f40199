// Scene geometry and ground truth: what is where in the world, projected through the camera.
#include "cdpr/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <string>

#include "cdpr/core/units.hpp"
#include "render_layers.hpp"

namespace cdpr::sim {

using detail::project_outline;

namespace {

using detail::SceneRng;
using Poly3 = std::vector<Eigen::Vector3d>;

struct PlacedDistractor {
  std::string kind;
  Poly3 outline;
  Eigen::Vector3d center_mm;
};

struct Layout {
  CameraModel camera;
  SceneTruth truth;
  std::vector<PlacedDistractor> distractors;
  std::vector<Poly3> crossing_cables;
};

Poly3 rectangle(const Eigen::Vector2d& c, double w, double h, double angle_rad, double z) {
  const Eigen::Vector2d u(std::cos(angle_rad), std::sin(angle_rad));
  const Eigen::Vector2d v(-u.y(), u.x());
  Poly3 p;
  for (const auto& [su, sv] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    const Eigen::Vector2d q = c + 0.5 * w * su * u + 0.5 * h * sv * v;
    p.emplace_back(q.x(), q.y(), z);
  }
  return p;
}

Poly3 disk(const Eigen::Vector2d& c, double diameter, double z) {
  // Fine enough that the polygon's deviation from the circle is well below a pixel.
  const int n = std::clamp(static_cast<int>(diameter * 1.5), 16, 256);
  Poly3 p;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    p.emplace_back(c.x() + 0.5 * diameter * std::cos(a), c.y() + 0.5 * diameter * std::sin(a), z);
  }
  return p;
}

// A straight strip of width w from a to b (3-D ends), as a world quadrilateral.
Poly3 strip(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double w) {
  Eigen::Vector2d d = (b - a).head<2>();
  if (d.norm() < 1e-9) d = Eigen::Vector2d(1, 0);
  const Eigen::Vector2d n = Eigen::Vector2d(-d.y(), d.x()).normalized() * (0.5 * w);
  const Eigen::Vector3d n3(n.x(), n.y(), 0.0);
  return {a - n3, b - n3, b + n3, a + n3};
}


// The world corners of a square turned by angle_rad in its plane, in the order of rectangle().
std::array<Eigen::Vector3d, 4> square_corners(const Eigen::Vector3d& c, double size_mm, double angle_rad) {
  const Poly3 p = rectangle(c.head<2>(), size_mm, size_mm, angle_rad, c.z());
  return {p[0], p[1], p[2], p[3]};
}

LandmarkTruth square_truth(const CameraModel& cam, const std::string& name, double size_mm,
                           const Eigen::Vector3d& c, double angle_rad = 0.0) {
  LandmarkTruth t;
  t.name = name;
  t.size_mm = size_mm;
  t.center_mm = c;
  t.center_px = cam.project(c);
  const auto world = square_corners(c, size_mm, angle_rad);
  std::array<Eigen::Vector2d, 4> px;
  for (int i = 0; i < 4; ++i) px[i] = cam.project(world[i]);
  // World order is TL, TR, BR, BL for a camera (and a landmark turn) of less than 45 degrees
  // roll; pick the image's top-left by direction from the centre so a larger roll still orders
  // correctly.
  int first = 0;
  double best = -1e300;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d d = (px[i] - t.center_px).normalized();
    const double score = -(d.x() + d.y());  // toward (-1, -1)
    if (score > best) {
      best = score;
      first = i;
    }
  }
  // Clockwise in the image (y down) is TL -> TR -> BR -> BL.
  const double orient = polygon_area(px);
  for (int i = 0; i < 4; ++i) {
    const int j = orient > 0 ? (first + i) % 4 : (first - i + 4) % 4;
    t.corners_px[i] = px[j];
  }
  return t;
}

bool finite_all(std::initializer_list<double> v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// The surroundings' numbers: landmarks they refer to exist, sizes positive, all finite.
Result<void> check_surroundings(const SceneSpec& spec) {
  const int n = static_cast<int>(spec.fixed_landmarks.size());
  auto known = [n](int landmark) { return landmark == kEffectorLandmark || (landmark >= 0 && landmark < n); };
  for (const auto& d : spec.pulley_diameters_mm) {
    if (d && !(*d > 0 && std::isfinite(*d))) return fail("pulley diameters must be positive");
  }
  if (!std::isfinite(spec.effector_rotation_deg)) return fail("effector rotation must be finite");
  for (const auto& s : spec.side_strips) {
    if (!known(s.landmark) || s.side < 0 || s.side > 3) return fail("side strip: no such landmark or side");
    if (!finite_all({s.gap_mm, s.width_mm, s.length_mm, s.offset_mm, s.texture_period_px}) || !(s.width_mm > 0) ||
        s.length_mm < 0 || !(s.texture_period_px > 0)) {
      return fail("side strip: width and texture period must be positive, all numbers finite");
    }
  }
  for (const auto& b : spec.shadow_bands) {
    if (!known(b.landmark)) return fail("shadow band: no such landmark");
    if (!finite_all({b.angle_deg, b.offset_px, b.width_px, b.factor, b.softness_px, b.length_px}) ||
        !(b.width_px > 0) || !(b.factor > 0) || b.softness_px < 0 || b.length_px < 0) {
      return fail("shadow band: width and factor must be positive, softness and length not negative");
    }
  }
  for (const auto& r : spec.light_ramps) {
    if (!known(r.landmark)) return fail("light ramp: no such landmark");
    if (!finite_all({r.angle_deg, r.change, r.length_px}) || !(r.length_px > 0) || std::abs(r.change) >= 2.0) {
      return fail("light ramp: length must be positive and |change| below 2");
    }
  }
  const auto& p = spec.paper;
  if (!finite_all({p.level_variation, p.level_cell_px, p.grain}) || !(p.level_cell_px > 0) ||
      std::abs(p.level_variation) + std::abs(p.grain) >= 1.0) {
    return fail("paper texture: cell size must be positive and the variations sum below 1");
  }
  return {};
}

bool inside_image(const CameraIntrinsics& k, const Eigen::Vector2d& p, double margin) {
  return p.x() >= margin && p.y() >= margin && p.x() <= k.width_px - 1 - margin && p.y() <= k.height_px - 1 - margin;
}

Result<Layout> make_layout(const SceneSpec& spec, const Eigen::Vector2d& effector_mm) {
  if (!effector_mm.allFinite() || !std::isfinite(spec.effector_plane_offset_mm)) {
    return fail("effector position must be finite");
  }
  if (!(spec.effector_size_mm > 0) || !(spec.platform_size_mm > 0)) return fail("effector sizes must be positive");
  if (auto ok = check_surroundings(spec); !ok) return std::unexpected(ok.error());
  auto cam = CameraModel::create(spec.camera, spec.placement);
  if (!cam) return std::unexpected(cam.error());
  Layout l{*cam, {}, {}, {}};
  l.truth.effector_mm = effector_mm;
  for (const auto& f : spec.fixed_landmarks) {
    if (!(f.size_mm > 0) || !f.center_mm.allFinite()) return fail("landmark " + f.name + ": bad size or centre");
    l.truth.landmarks.push_back(square_truth(l.camera, f.name, f.size_mm, {f.center_mm.x(), f.center_mm.y(), 0.0}));
  }
  const Eigen::Vector3d eff(effector_mm.x(), effector_mm.y(), spec.effector_plane_offset_mm);
  l.truth.landmarks.push_back(
      square_truth(l.camera, "effector", spec.effector_size_mm, eff, deg_to_rad(spec.effector_rotation_deg)));
  for (const auto& t : l.truth.landmarks) {
    if (l.camera.depth_mm(t.center_mm) <= 1.0) return fail("landmark " + t.name + " is behind the camera");
    for (const auto& c : t.corners_px) {
      if (!inside_image(spec.camera, c, 2.0)) return fail("landmark " + t.name + " is outside the image");
    }
  }

  // Distractors: seeded positions on the pulley plane, clear of the landmarks and the platform.
  SceneRng rng(spec.seed ^ 0xD15C0u);
  const auto& d = spec.distractors;
  struct Keepout {
    Eigen::Vector2d c;
    double r;
  };
  std::vector<Keepout> keep;
  for (const auto& f : spec.fixed_landmarks) keep.push_back({f.center_mm, 0.75 * f.size_mm});
  keep.push_back({effector_mm, 0.75 * std::max(spec.platform_size_mm, spec.effector_size_mm)});
  const Eigen::Vector2d lo = spec.frame_min_mm, hi = spec.frame_max_mm;
  auto place = [&](double radius) -> std::optional<Eigen::Vector2d> {
    for (int attempt = 0; attempt < 400; ++attempt) {
      const Eigen::Vector2d c(rng.uniform(lo.x() + radius, hi.x() - radius), rng.uniform(lo.y() + radius, hi.y() - radius));
      bool ok = inside_image(spec.camera, l.camera.project({c.x(), c.y(), 0.0}), radius + 10.0);
      for (const auto& k : keep) ok = ok && (c - k.c).norm() > k.r + radius + 15.0;
      if (ok) {
        keep.push_back({c, radius});
        return c;
      }
    }
    return std::nullopt;
  };
  for (int i = 0; i < d.disks; ++i) {
    const double dia = rng.uniform(40.0, 110.0);
    if (auto c = place(0.5 * dia)) l.distractors.push_back({"disk", disk(*c, dia, 0.0), {c->x(), c->y(), 0.0}});
  }
  for (int i = 0; i < d.rectangles; ++i) {
    const double w = rng.uniform(70.0, 130.0);
    const double h = w / rng.uniform(1.6, 2.6);
    const double a = deg_to_rad(rng.uniform(-30.0, 30.0));
    if (auto c = place(0.5 * std::hypot(w, h))) {
      l.distractors.push_back({"rectangle", rectangle(*c, w, h, a, 0.0), {c->x(), c->y(), 0.0}});
    }
  }
  for (int i = 0; i < d.specks; ++i) {
    const double dia = rng.uniform(2.0, 6.0);
    if (auto c = place(0.5 * dia)) l.distractors.push_back({"speck", disk(*c, dia, 0.0), {c->x(), c->y(), 0.0}});
  }
  for (const auto& p : l.distractors) l.truth.distractors.push_back({p.kind, l.camera.project(p.center_mm)});
  if (d.crossing_cables) {
    for (const auto& t : l.truth.landmarks) {
      const double a = rng.uniform(0.0, kPi);
      const Eigen::Vector3d u(std::cos(a), std::sin(a), 0.0);
      const Eigen::Vector3d off(rng.uniform(-0.2, 0.2) * t.size_mm, rng.uniform(-0.2, 0.2) * t.size_mm, 0.0);
      const Eigen::Vector3d c = t.center_mm + off;
      l.crossing_cables.push_back(strip(c - 1.3 * t.size_mm * u, c + 1.3 * t.size_mm * u, d.crossing_cable_width_mm));
    }
  }
  return l;
}

}  // namespace

Result<void> detail::project_outline(const CameraModel& cam, const std::vector<Eigen::Vector3d>& world,
                                     std::vector<Eigen::Vector2d>& out) {
  out.clear();
  const bool curved = cam.intrinsics().has_distortion();
  for (std::size_t i = 0; i < world.size(); ++i) {
    const Eigen::Vector3d& a = world[i];
    const Eigen::Vector3d& b = world[(i + 1) % world.size()];
    if (cam.depth_mm(a) <= 1.0) return fail("a scene point is behind the camera");
    const Eigen::Vector2d pa = cam.project(a);
    int n = 1;
    if (curved) n = std::clamp(static_cast<int>(std::ceil((cam.project(b) - pa).norm())), 1, 4096);
    out.push_back(pa);
    for (int k = 1; k < n; ++k) out.push_back(cam.project(a + (b - a) * (static_cast<double>(k) / n)));
  }
  return {};
}

Result<SceneTruth> scene_truth(const SceneSpec& spec, const Eigen::Vector2d& effector_mm) {
  auto l = make_layout(spec, effector_mm);
  if (!l) return std::unexpected(l.error());
  return std::move(l->truth);
}

namespace {

// World polygons onto the canvas through the camera, with exact coverage.
struct Painter {
  const CameraModel& cam;
  detail::Canvas& canvas;
  CoverageRaster raster{};
  std::vector<Eigen::Vector2d> px{};

  Result<void> fill(const Poly3& world, const Bgr& colour) {
    if (auto ok = project_outline(cam, world, px); !ok) return ok;
    detail::fill_polygon(canvas, raster, px, colour);
    return {};
  }
  template <class Shade>
  Result<void> fill_shaded(const Poly3& world, Shade&& shade) {
    if (auto ok = project_outline(cam, world, px); !ok) return ok;
    detail::fill_polygon_shaded(canvas, raster, px, shade);
    return {};
  }
};

std::vector<detail::LandmarkPose> landmark_poses(const SceneSpec& spec, const SceneTruth& truth) {
  std::vector<detail::LandmarkPose> out;
  for (std::size_t i = 0; i < truth.landmarks.size(); ++i) {
    const LandmarkTruth& t = truth.landmarks[i];
    const bool effector = i + 1 == truth.landmarks.size();
    out.push_back({t.center_mm, t.size_mm, effector ? deg_to_rad(spec.effector_rotation_deg) : 0.0, t.center_px});
  }
  return out;
}

// The robot's frame: four bars around the pulleys, then the pulley disks.
Result<void> draw_frame(Painter& paint, const SceneSpec& spec) {
  const Eigen::Vector2d lo = spec.frame_min_mm, hi = spec.frame_max_mm;
  const double bar = spec.frame_bar_mm;
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const Eigen::Vector2d size = hi - lo;
  const std::array<Poly3, 4> bars{rectangle({mid.x(), lo.y() + 0.5 * bar}, size.x(), bar, 0, 0),
                                  rectangle({mid.x(), hi.y() - 0.5 * bar}, size.x(), bar, 0, 0),
                                  rectangle({lo.x() + 0.5 * bar, mid.y()}, bar, size.y(), 0, 0),
                                  rectangle({hi.x() - 0.5 * bar, mid.y()}, bar, size.y(), 0, 0)};
  for (const auto& b : bars) {
    if (auto ok = paint.fill(b, spec.frame_colour); !ok) return ok;
  }
  for (std::size_t i = 0; i < spec.pulleys_mm.size(); ++i) {
    const double dia = spec.pulley_diameters_mm[i].value_or(spec.pulley_diameter_mm);
    const Bgr colour = spec.pulley_colours[i].value_or(spec.pulley_colour);
    if (auto ok = paint.fill(disk(spec.pulleys_mm[i], dia, 0.0), colour); !ok) return ok;
  }
  return {};
}

// The strips beside the fixed landmarks (effector = false) or beside the effector.
Result<void> draw_strips(Painter& paint, const SceneSpec& spec, std::span<const detail::LandmarkPose> poses,
                         bool effector) {
  for (const auto& s : spec.side_strips) {
    if ((s.landmark == kEffectorLandmark) != effector) continue;
    const auto& lm = effector ? poses.back() : poses[static_cast<std::size_t>(s.landmark)];
    if (auto ok = paint.fill_shaded(detail::side_strip_outline(lm, s), detail::StripShade(paint.cam, lm, s)); !ok) {
      return ok;
    }
  }
  return {};
}

// Red paper (landmarks and the red distractors), with the paper's texture when it has one.
Result<void> draw_paper(Painter& paint, const SceneSpec& spec, const Poly3& outline) {
  if (spec.paper.level_variation == 0.0 && spec.paper.grain == 0.0) return paint.fill(outline, spec.landmark_colour);
  return paint.fill_shaded(outline, detail::PaperShade(spec.paper, spec.landmark_colour, spec.seed * 0x2545F4914F6CDD1Dull + 3));
}

Result<void> draw_scene(Painter& paint, const SceneSpec& spec, const Layout& layout, const Eigen::Vector2d& effector_mm) {
  const double z_eff = spec.effector_plane_offset_mm;
  const Eigen::Vector3d eff(effector_mm.x(), effector_mm.y(), z_eff);
  const auto poses = landmark_poses(spec, layout.truth);
  // Back to front: frame bars, pulleys, strips beside the fixed landmarks, cables, platform,
  // strips on it, landmarks, distractors, crossing cables.
  if (auto ok = draw_frame(paint, spec); !ok) return ok;
  if (auto ok = draw_strips(paint, spec, poses, false); !ok) return ok;
  if (spec.draw_cables) {
    for (const auto& p : spec.pulleys_mm) {
      if (auto ok = paint.fill(strip({p.x(), p.y(), 0.0}, eff, spec.cable_diameter_mm), spec.cable_colour); !ok) return ok;
    }
  }
  const double turn = deg_to_rad(spec.effector_rotation_deg);
  const Poly3 platform = rectangle(effector_mm, spec.platform_size_mm, spec.platform_size_mm, turn, z_eff);
  if (auto ok = paint.fill(platform, spec.platform_colour); !ok) return ok;
  if (auto ok = draw_strips(paint, spec, poses, true); !ok) return ok;
  for (const auto& lm : poses) {
    if (auto ok = draw_paper(paint, spec, rectangle(lm.center_mm.head<2>(), lm.size_mm, lm.size_mm, lm.rotation_rad,
                                                    lm.center_mm.z()));
        !ok) {
      return ok;
    }
  }
  for (const auto& d : layout.distractors) {
    if (auto ok = draw_paper(paint, spec, d.outline); !ok) return ok;
  }
  for (const auto& c : layout.crossing_cables) {
    if (auto ok = paint.fill(c, spec.crossing_cable_colour); !ok) return ok;
  }
  return {};
}

}  // namespace

struct RenderScratch::Buffers {
  detail::Canvas canvas;
  detail::EffectsScratchPtr effects = detail::make_effects_scratch();
};

RenderScratch::RenderScratch() : buffers_(std::make_unique<Buffers>()) {}
RenderScratch::~RenderScratch() = default;
RenderScratch::RenderScratch(RenderScratch&&) noexcept = default;
RenderScratch& RenderScratch::operator=(RenderScratch&&) noexcept = default;

Result<RenderedFrame> render_scene(const SceneSpec& spec, const Eigen::Vector2d& effector_mm) {
  RenderScratch scratch;
  return render_scene(spec, effector_mm, scratch);
}

Result<RenderedFrame> render_scene(const SceneSpec& spec, const Eigen::Vector2d& effector_mm, RenderScratch& scratch) {
  auto layout = make_layout(spec, effector_mm);
  if (!layout) return std::unexpected(layout.error());
  RenderScratch::Buffers& mem = scratch.buffers();
  detail::Canvas& canvas = mem.canvas;
  canvas.width = spec.camera.width_px;
  canvas.height = spec.camera.height_px;
  // Every pixel is painted by the background first, so the reused planes need no clearing.
  canvas.bgr.resize(static_cast<std::size_t>(canvas.width) * canvas.height * 3);
  detail::paint_background(canvas, spec, spec.seed * 0x100000001B3ull + 1, mem.effects.get());
  Painter paint{layout->camera, canvas};
  if (auto ok = draw_scene(paint, spec, *layout, effector_mm); !ok) return std::unexpected(ok.error());
  if (!spec.shadow_bands.empty() || !spec.light_ramps.empty()) {
    std::vector<Eigen::Vector2d> centres;
    for (const auto& t : layout->truth.landmarks) centres.push_back(t.center_px);
    detail::apply_local_light(canvas, spec, centres);
  }
  RenderedFrame frame;
  detail::develop(canvas, spec, spec.seed * 0x9E3779B97F4A7C15ull + 7, frame.image, mem.effects.get());
  frame.truth = std::move(layout->truth);
  return frame;
}

}  // namespace cdpr::sim
