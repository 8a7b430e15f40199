// The scan renderer: rays from the camera into the laser plane's neighbourhood, the first hit on
// the solid (its walls below and above the step, the step face, the top face), the laser sheet's
// Gaussian thickness, the in-plane shadow from the laser's fan origin; then blur, speckle, a
// glint, ambient light and sensor noise. The truth is the outline at the section offset, kept
// where it faces and is seen by both camera and laser, projected through the same camera.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "cdpr/sim/scan_render.hpp"
#include "cdpr/sim/scene_raster.hpp"

namespace cdpr::sim {

namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;
constexpr double kDeg = std::numbers::pi / 180.0;

// A closed outline in the plane frame with bounding boxes per chunk of edges, so a ray tests
// only the few edges near it.
struct Outline {
  std::vector<V2> p;
  struct Chunk {
    std::size_t begin, end;
    V2 lo, hi;
  };
  std::vector<Chunk> chunks;
  V2 lo, hi;  // bounding box

  explicit Outline(std::vector<V2> pts) : p(std::move(pts)) {
    lo = hi = p.front();
    for (const V2& q : p) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    constexpr std::size_t kChunk = 48;
    for (std::size_t b = 0; b < p.size(); b += kChunk) {
      const std::size_t e = std::min(p.size(), b + kChunk);
      Chunk c{b, e, p[b], p[b]};
      for (std::size_t i = b; i <= e; ++i) {
        const V2& q = p[i % p.size()];
        c.lo = c.lo.cwiseMin(q);
        c.hi = c.hi.cwiseMax(q);
      }
      chunks.push_back(c);
    }
  }

  // Calls f(t, edge) for every crossing of o + t d, t in [t0, t1], with an edge.
  template <class F>
  void crossings(const V2& o, const V2& d, double t0, double t1, F&& f) const {
    const V2 a = o + t0 * d, b = o + t1 * d;
    const V2 rlo = a.cwiseMin(b), rhi = a.cwiseMax(b);
    for (const Chunk& c : chunks) {
      if (c.hi.x() < rlo.x() || c.lo.x() > rhi.x() || c.hi.y() < rlo.y() || c.lo.y() > rhi.y()) continue;
      for (std::size_t i = c.begin; i < c.end; ++i) {
        const V2& e0 = p[i];
        const V2 e = p[(i + 1) % p.size()] - e0;
        const double den = d.x() * e.y() - d.y() * e.x();
        if (den == 0.0) continue;
        const V2 w = e0 - o;
        const double t = (w.x() * e.y() - w.y() * e.x()) / den;
        const double u = (w.x() * d.y() - w.y() * d.x()) / den;
        if (t >= t0 && t <= t1 && u >= 0.0 && u < 1.0) f(t, i);
      }
    }
  }

  // The largest t <= t1 at which o + t d can still be inside the bounding box.
  double clip(const V2& o, const V2& d, double t1) const {
    for (int k = 0; k < 2; ++k) {
      if (d[k] > 0) t1 = std::min(t1, (hi[k] - o[k]) / d[k]);
      if (d[k] < 0) t1 = std::min(t1, (lo[k] - o[k]) / d[k]);
    }
    return t1;
  }

  bool inside(const V2& q) const {
    if (q.x() < lo.x() || q.x() > hi.x() || q.y() < lo.y() || q.y() > hi.y()) return false;
    int n = 0;
    crossings(q, V2(1.0, 0.0), 0.0, hi.x() - q.x() + 1.0, [&](double, std::size_t) { ++n; });
    return (n & 1) != 0;
  }

  V2 normal(std::size_t i) const {  // outward for a counter-clockwise outline
    const V2 e = p[(i + 1) % p.size()] - p[i];
    return V2(e.y(), -e.x()).normalized();
  }
};

// The solid as one view places it in the plane frame: the outlines below and above the step.
struct PlacedSolid {
  Outline low, high;
  double offset, step_z, length;

  PlacedSolid(const ScanScene& s, const ScanView& v)
      : low(place(s, v, 0.0)), high(place(s, v, s.solid.length_mm)), offset(v.offset_mm),
        step_z(s.solid.kind == ScanSolid::Kind::connector ? s.solid.step_z_mm : s.solid.length_mm),
        length(s.solid.length_mm) {}

  static std::vector<V2> place(const ScanScene& s, const ScanView& v, double z) {
    std::vector<V2> pts = s.solid.section(z);
    const Eigen::Rotation2Dd r(v.angle_deg * kDeg);
    for (V2& q : pts) q = r * q + s.axis_mm;
    return pts;
  }
  double z_obj(double z_plane) const { return z_plane + offset; }
  const Outline& at(double z_plane) const { return z_obj(z_plane) < step_z ? low : high; }
};

struct Hit {
  double t;
  bool wall;
  std::size_t edge;
  const Outline* outline;
};

// The first entry of o + t d (t in [t0, t1]) into the solid.
std::optional<Hit> first_hit(const PlacedSolid& s, const V3& o, const V3& d, double t0, double t1) {
  std::optional<Hit> best;
  auto keep = [&](double t, bool wall, std::size_t edge, const Outline* ol) {
    if (!best || t < best->t) best = Hit{t, wall, edge, ol};
  };
  const V2 o2 = o.head<2>(), d2 = d.head<2>();
  auto walls = [&](const Outline& ol, double zlo, double zhi) {
    ol.crossings(o2, d2, t0, t1, [&](double t, std::size_t i) {
      const double z = s.z_obj(o.z() + t * d.z());
      if (z >= zlo && z < zhi && d2.dot(ol.normal(i)) < 0.0) keep(t, true, i, &ol);  // entering
    });
  };
  walls(s.low, 0.0, s.step_z);
  if (s.step_z < s.length) walls(s.high, s.step_z, s.length);
  auto face = [&](double z_obj_face, const Outline& in, const Outline* out) {
    if (d.z() == 0.0) return;
    const double t = (z_obj_face - s.offset - o.z()) / d.z();
    if (t < t0 || t > t1) return;
    const V2 q = o2 + t * d2;
    if (in.inside(q) && (out == nullptr || !out->inside(q))) keep(t, false, 0, &in);
  };
  if (s.step_z < s.length) face(s.step_z, s.low, &s.high);
  face(s.length, s.high, nullptr);
  return best;
}

// The laser's fan reaches q (plane frame, on edge `edge` of `ol`) without crossing the outline.
bool lit(const Outline& ol, const V2& q, std::size_t edge, const V2& source) {
  const V2 d = source - q;
  if (ol.normal(edge).dot(d) <= 0.0) return false;
  bool blocked = false;
  ol.crossings(q, d, 1e-7, std::max(1e-7, ol.clip(q, d, 1.0)), [&](double, std::size_t i) { blocked = blocked || i != edge; });
  return !blocked;
}

}  // namespace

Eigen::Vector3d ScanCamera::centre() const {
  const double i = inclination_deg * kDeg;
  return V3(look_at_mm.x(), look_at_mm.y(), 0.0) + distance_mm * V3(0.0, -std::cos(i), std::sin(i));
}

Eigen::Matrix3d ScanCamera::rotation() const {
  const double i = inclination_deg * kDeg;
  const V3 z(0.0, std::cos(i), -std::sin(i));
  const V3 x(1.0, 0.0, 0.0);
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = z.cross(x);
  r.row(2) = z;
  return r;
}

bool ScanCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d& px) const {
  const V3 c = rotation() * (p - centre());
  if (c.z() <= 1e-9) return false;
  px = V2(fx() * c.x() / c.z() + cx(), fy() * c.y() / c.z() + cy());
  return true;
}

Eigen::Vector2d ScanCamera::pixel_to_plane(const Eigen::Vector2d& px) const {
  const V3 d = rotation().transpose() * V3((px.x() - cx()) / fx(), (px.y() - cy()) / fy(), 1.0);
  const V3 c = centre();
  return (c + d * (-c.z() / d.z())).head<2>();
}

Eigen::Matrix3d ScanCamera::plane_homography() const {
  // Plane point (x, y, 0) -> pixel is K [r1 r2 t]; its inverse maps pixels to the plane.
  Eigen::Matrix3d k;
  k << fx(), 0, cx(), 0, fy(), cy(), 0, 0, 1;
  const Eigen::Matrix3d r = rotation();
  const V3 t = -r * centre();
  Eigen::Matrix3d m;
  m.col(0) = r.col(0);
  m.col(1) = r.col(1);
  m.col(2) = t;
  Eigen::Matrix3d h = (k * m).inverse();
  return h / h(2, 2);
}

Eigen::Vector2d PlaneBoard::to_plane(const Eigen::Vector2d& board_mm) const {
  return Eigen::Rotation2Dd(angle_deg * kDeg) * board_mm + origin_mm;
}

namespace {

// The true trace: outline vertices at the section that face, and are seen by, camera and laser.
void trace_truth(const ScanScene& sc, const ScanView& v, const PlacedSolid& solid, ScanFrame& f) {
  const Outline& ol = solid.at(0.0);
  const std::vector<V2> obj = sc.solid.section(v.offset_mm);
  const V3 cam = sc.camera.centre();
  std::vector<ScanTruthPoint> run;
  auto flush = [&] {
    if (!run.empty()) f.runs.push_back(std::move(run));
    run.clear();
  };
  for (std::size_t i = 0; i < ol.p.size(); ++i) {
    const V2& q = ol.p[i];
    const V3 p(q.x(), q.y(), 0.0);
    const bool facing = ol.normal(i).dot(cam.head<2>() - q) > 0.0;
    bool seen = facing && lit(ol, q, i, sc.laser_source_mm);
    if (seen) seen = !first_hit(solid, p + 1e-6 * (cam - p), cam - p, 1e-6, 1.0).has_value();
    V2 px;
    if (seen) seen = sc.camera.project(p, px) && px.x() >= 0 && px.y() >= 0 && px.x() <= sc.camera.width - 1 &&
                     px.y() <= sc.camera.height - 1;
    if (!seen) {
      flush();
      continue;
    }
    run.push_back({px, q, obj[i]});
    f.trace.push_back(run.back());
  }
  flush();
  // The outline is closed: a run through the start vertex is one run.
  if (f.runs.size() > 1 && f.runs.front().front().object_mm == obj.front() &&
      f.runs.back().back().object_mm == obj.back()) {
    f.runs.back().insert(f.runs.back().end(), f.runs.front().begin(), f.runs.front().end());
    f.runs.erase(f.runs.begin());
  }
}

// Laser light reaching the camera through pixel position px (one ray), DN before noise.
double laser_radiance(const ScanScene& sc, const PlacedSolid& solid, const V2& px) {
  const ScanCamera& cam = sc.camera;
  const V3 c = cam.centre();
  const V3 d = cam.rotation().transpose() * V3((px.x() - cam.cx()) / cam.fx(), (px.y() - cam.cy()) / cam.fy(), 1.0);
  // exp(-2 (z / w)^2) < 1e-5 beyond 2.4 w: only hits within that band matter, and a ray that
  // hits the solid earlier (nothing is above the solid's top) is occluded.
  const double band = 2.4 * sc.effects.line_waist_mm;
  const double t0 = std::max(0.0, (solid.length - solid.offset - c.z()) / d.z() - 1e-6);
  const double t1 = (-band - c.z()) / d.z();
  const auto hit = first_hit(solid, c, d, t0, t1);
  if (!hit || !hit->wall) return 0.0;
  const V3 x = c + hit->t * d;
  if (std::abs(x.z()) > band) return 0.0;
  const Outline& ol = *hit->outline;
  const V2 q = x.head<2>();
  if (!lit(ol, q, hit->edge, sc.laser_source_mm)) return 0.0;
  const double cosine = ol.normal(hit->edge).dot((sc.laser_source_mm - q).normalized());
  const double w = sc.effects.line_waist_mm;
  return sc.effects.peak_dn * sc.effects.albedo * cosine * std::exp(-2.0 * x.z() * x.z() / (w * w));
}

// Pixels near the true trace (where the laser can show), as a mask.
cv::Mat band_mask(const ScanScene& sc, const ScanFrame& f) {
  cv::Mat mask = cv::Mat::zeros(sc.camera.height, sc.camera.width, CV_8U);
  for (const ScanTruthPoint& t : f.trace) {
    V2 up;
    if (!sc.camera.project(V3(t.plane_mm.x(), t.plane_mm.y(), sc.effects.line_waist_mm), up)) continue;
    const int r = static_cast<int>(std::ceil(2.4 * (up - t.px).norm() + 1.5 + 3.0 * sc.effects.blur_px));
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(t.px.x())), static_cast<int>(std::lround(t.px.y()))), r,
               cv::Scalar(255), cv::FILLED);
  }
  return mask;
}

cv::Mat speckle_field(const ScanEffects& e, int w, int h, std::mt19937_64& rng) {
  cv::Mat n(h, w, CV_32F);
  std::normal_distribution<float> g(0.f, 1.f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) n.at<float>(y, x) = g(rng);
  }
  cv::GaussianBlur(n, n, cv::Size(0, 0), e.speckle_grain_px);
  cv::Scalar mean, sd;
  cv::meanStdDev(n, mean, sd);
  cv::Mat out = (n - mean[0]) * (e.speckle / std::max(1e-12, sd[0])) + 1.0;
  return cv::max(out, 0.0);
}

// Blur, speckle (on the laser light), ambient, noise, 8-bit quantisation into f.gray.
void finish(const ScanEffects& e, cv::Mat laser, const cv::Mat& ambient, std::mt19937_64& rng, ScanFrame& f) {
  if (e.speckle > 0.0) laser = laser.mul(speckle_field(e, laser.cols, laser.rows, rng));
  cv::Mat img = laser + ambient;
  if (e.blur_px > 0.0) cv::GaussianBlur(img, img, cv::Size(0, 0), e.blur_px);
  std::normal_distribution<float> g(0.f, static_cast<float>(e.read_noise_dn));
  f.width = img.cols;
  f.height = img.rows;
  f.gray.resize(static_cast<std::size_t>(img.cols) * static_cast<std::size_t>(img.rows));
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const float v = img.at<float>(y, x) + (e.read_noise_dn > 0.0 ? g(rng) : 0.f);
      f.gray[static_cast<std::size_t>(y * img.cols + x)] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
}

cv::Mat ambient_light(const ScanEffects& e, int w, int h, double gain) {
  cv::Mat a(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      a.at<float>(y, x) = static_cast<float>(gain * (e.ambient_dn + e.ambient_gradient_dn * x / std::max(1, w - 1)));
    }
  }
  return a;
}

Result<void> check_scene(const ScanScene& sc, const ScanView& v) {
  const ScanEffects& e = sc.effects;
  if (!std::isfinite(v.offset_mm) || !std::isfinite(v.angle_deg)) return fail("view offset and angle must be finite");
  if (v.offset_mm <= 0.0 || v.offset_mm >= sc.solid.length_mm) {
    return fail("section offset must lie inside the solid's length (0, " + std::to_string(sc.solid.length_mm) + ") mm");
  }
  if (e.supersample < 1 || e.supersample > 8) return fail("supersample must be 1..8");
  if (!(e.line_waist_mm > 0.0) || !(e.peak_dn >= 0.0) || !(e.read_noise_dn >= 0.0) || !(e.speckle >= 0.0)) {
    return fail("laser waist must be > 0 and peak, noise and speckle >= 0");
  }
  return {};
}

}  // namespace

Result<ScanFrame> render_scan(const ScanScene& sc, const ScanView& v, std::uint64_t seed) {
  if (auto ok = check_scene(sc, v); !ok) return std::unexpected(ok.error());
  const PlacedSolid solid(sc, v);
  ScanFrame f;
  trace_truth(sc, v, solid, f);
  const int w = sc.camera.width, h = sc.camera.height, n = sc.effects.supersample;
  const cv::Mat mask = band_mask(sc, f);
  cv::Mat laser = cv::Mat::zeros(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (mask.at<std::uint8_t>(y, x) == 0) continue;
      double sum = 0.0;
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) sum += laser_radiance(sc, solid, V2(x - 0.5 + (i + 0.5) / n, y - 0.5 + (j + 0.5) / n));
      }
      laser.at<float>(y, x) = static_cast<float>(sum / (n * n));
    }
  }
  std::mt19937_64 rng(seed);
  if (sc.effects.specular_dn > 0.0 && !f.trace.empty()) {
    // A glint where the surface mirrors the laser into the lens: on the trace, at a random place.
    std::uniform_int_distribution<std::size_t> pick(f.trace.size() / 4, 3 * f.trace.size() / 4);
    const V2 g = f.trace[pick(rng)].px;
    cv::Mat spot = cv::Mat::zeros(h, w, CV_32F);
    spot.at<float>(std::clamp(static_cast<int>(g.y()), 0, h - 1), std::clamp(static_cast<int>(g.x()), 0, w - 1)) = 1.f;
    cv::GaussianBlur(spot, spot, cv::Size(0, 0), sc.effects.specular_radius_px);
    double mx = 0;
    cv::minMaxLoc(spot, nullptr, &mx);
    laser += spot * (sc.effects.specular_dn / std::max(mx, 1e-12));
  }
  finish(sc.effects, laser, ambient_light(sc.effects, w, h, 1.0), rng, f);
  return f;
}

Result<ScanFrame> render_plane_board(const ScanCamera& cam, const PlaneBoard& b, const ScanEffects& e,
                                     std::uint64_t seed) {
  if (b.cols < 3 || b.rows < 3 || !(b.square_mm > 0.0)) return fail("board needs >= 3x3 inner corners and a square > 0");
  const int w = cam.width, h = cam.height;
  cv::Mat img(h, w, CV_32F, cv::Scalar(40.0));
  CoverageRaster raster;
  auto paint = [&](double x0, double y0, double x1, double y1, double delta) {
    std::vector<V2> poly;
    for (const V2& c : {V2(x0, y0), V2(x1, y0), V2(x1, y1), V2(x0, y1)}) {
      const V2 q = b.to_plane(c);
      V2 px;
      if (!cam.project(V3(q.x(), q.y(), 0.0), px)) return;
      poly.push_back(px);
    }
    raster.rasterize(poly, w, h);
    for (int r = 0; r < raster.rows(); ++r) {
      for (int c = 0; c < raster.cols(); ++c) {
        img.at<float>(raster.y0() + r, raster.x0() + c) += static_cast<float>(delta * raster.at(c, r));
      }
    }
  };
  const double s = b.square_mm;
  paint(-2.0 * s, -2.0 * s, (b.cols + 1) * s, (b.rows + 1) * s, 170.0);  // white card with a margin
  for (int j = -1; j < b.rows; ++j) {
    for (int i = -1; i < b.cols; ++i) {
      if (((i + j) & 1) == 0) paint(i * s, j * s, (i + 1) * s, (j + 1) * s, -180.0);
    }
  }
  std::mt19937_64 rng(seed);
  ScanFrame f;
  ScanEffects plain = e;
  plain.speckle = 0.0;
  finish(plain, img, cv::Mat::zeros(h, w, CV_32F), rng, f);
  return f;
}

}  // namespace cdpr::sim
