// Scene geometry and ground truth: what is where in the world, projected through the camera.
#include "cdpr/sim/scene.hpp"

#include <algorithm>
#include <cmath>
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


LandmarkTruth square_truth(const CameraModel& cam, const std::string& name, double size_mm,
                           const Eigen::Vector3d& c) {
  LandmarkTruth t;
  t.name = name;
  t.size_mm = size_mm;
  t.center_mm = c;
  t.center_px = cam.project(c);
  const double h = 0.5 * size_mm;
  const std::array<Eigen::Vector3d, 4> world{c + Eigen::Vector3d(-h, -h, 0), c + Eigen::Vector3d(h, -h, 0),
                                             c + Eigen::Vector3d(h, h, 0), c + Eigen::Vector3d(-h, h, 0)};
  std::array<Eigen::Vector2d, 4> px;
  for (int i = 0; i < 4; ++i) px[i] = cam.project(world[i]);
  // World order is TL, TR, BR, BL for a camera that is not rolled by more than 45 degrees; pick
  // the image's top-left by direction from the centre so a larger roll still orders correctly.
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

bool inside_image(const CameraIntrinsics& k, const Eigen::Vector2d& p, double margin) {
  return p.x() >= margin && p.y() >= margin && p.x() <= k.width_px - 1 - margin && p.y() <= k.height_px - 1 - margin;
}

Result<Layout> make_layout(const SceneSpec& spec, const Eigen::Vector2d& effector_mm) {
  if (!effector_mm.allFinite() || !std::isfinite(spec.effector_plane_offset_mm)) {
    return fail("effector position must be finite");
  }
  if (!(spec.effector_size_mm > 0) || !(spec.platform_size_mm > 0)) return fail("effector sizes must be positive");
  auto cam = CameraModel::create(spec.camera, spec.placement);
  if (!cam) return std::unexpected(cam.error());
  Layout l{*cam, {}, {}, {}};
  l.truth.effector_mm = effector_mm;
  for (const auto& f : spec.fixed_landmarks) {
    if (!(f.size_mm > 0) || !f.center_mm.allFinite()) return fail("landmark " + f.name + ": bad size or centre");
    l.truth.landmarks.push_back(square_truth(l.camera, f.name, f.size_mm, {f.center_mm.x(), f.center_mm.y(), 0.0}));
  }
  const Eigen::Vector3d eff(effector_mm.x(), effector_mm.y(), spec.effector_plane_offset_mm);
  l.truth.landmarks.push_back(square_truth(l.camera, "effector", spec.effector_size_mm, eff));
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

Result<RenderedFrame> render_scene(const SceneSpec& spec, const Eigen::Vector2d& effector_mm) {
  auto layout = make_layout(spec, effector_mm);
  if (!layout) return std::unexpected(layout.error());
  const CameraModel& cam = layout->camera;
  detail::Canvas canvas{spec.camera.width_px, spec.camera.height_px, {}};
  canvas.bgr.resize(static_cast<std::size_t>(canvas.width) * canvas.height * 3);
  detail::paint_background(canvas, spec, spec.seed * 0x100000001B3ull + 1);

  CoverageRaster raster;
  std::vector<Eigen::Vector2d> px;
  auto draw = [&](const Poly3& world, const Bgr& colour) -> Result<void> {
    if (auto ok = project_outline(cam, world, px); !ok) return ok;
    detail::fill_polygon(canvas, raster, px, colour);
    return {};
  };
  const double z_eff = spec.effector_plane_offset_mm;
  const Eigen::Vector3d eff(effector_mm.x(), effector_mm.y(), z_eff);
  // Back to front: frame bars, pulleys, cables, platform, landmarks, distractors, crossing cables.
  const Eigen::Vector2d lo = spec.frame_min_mm, hi = spec.frame_max_mm;
  const double bar = spec.frame_bar_mm;
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const Eigen::Vector2d size = hi - lo;
  const std::array<Poly3, 4> bars{rectangle({mid.x(), lo.y() + 0.5 * bar}, size.x(), bar, 0, 0),
                                  rectangle({mid.x(), hi.y() - 0.5 * bar}, size.x(), bar, 0, 0),
                                  rectangle({lo.x() + 0.5 * bar, mid.y()}, bar, size.y(), 0, 0),
                                  rectangle({hi.x() - 0.5 * bar, mid.y()}, bar, size.y(), 0, 0)};
  for (const auto& b : bars) {
    if (auto ok = draw(b, spec.frame_colour); !ok) return std::unexpected(ok.error());
  }
  for (const auto& p : spec.pulleys_mm) {
    if (auto ok = draw(disk(p, spec.pulley_diameter_mm, 0.0), spec.pulley_colour); !ok) return std::unexpected(ok.error());
  }
  if (spec.draw_cables) {
    for (const auto& p : spec.pulleys_mm) {
      if (auto ok = draw(strip({p.x(), p.y(), 0.0}, eff, spec.cable_diameter_mm), spec.cable_colour); !ok) {
        return std::unexpected(ok.error());
      }
    }
  }
  if (auto ok = draw(rectangle(effector_mm, spec.platform_size_mm, spec.platform_size_mm, 0, z_eff), spec.platform_colour);
      !ok) {
    return std::unexpected(ok.error());
  }
  for (const auto& t : layout->truth.landmarks) {
    const Poly3 sq = rectangle(t.center_mm.head<2>(), t.size_mm, t.size_mm, 0, t.center_mm.z());
    if (auto ok = draw(sq, spec.landmark_colour); !ok) return std::unexpected(ok.error());
  }
  for (const auto& d : layout->distractors) {
    if (auto ok = draw(d.outline, spec.landmark_colour); !ok) return std::unexpected(ok.error());
  }
  for (const auto& c : layout->crossing_cables) {
    if (auto ok = draw(c, spec.crossing_cable_colour); !ok) return std::unexpected(ok.error());
  }

  RenderedFrame frame;
  detail::develop(canvas, spec, spec.seed * 0x9E3779B97F4A7C15ull + 7, frame.image);
  frame.truth = std::move(layout->truth);
  return frame;
}

}  // namespace cdpr::sim
