#include "refine.hpp"

#include <algorithm>
#include <cmath>

#include "signal.hpp"

namespace cdpr::vision::detail {

namespace {

constexpr double kStepAcross = 0.5;    // profile sample spacing, px
constexpr double kMinContrast = 20.0;  // excess red units between inside and outside
// Luma steps are weak in dim light (red paper against a dark pulley: ~15 DN at half light).
constexpr double kMinLumaContrast = 8.0;
// Weight of the luma line against the chroma line of a side when merging. Each line's sigma from
// its residual spread misses JPEG's errors, which are correlated along a side (8x8 blocks; Cr at
// half resolution and quantised more coarsely), so inverse-variance weights trust chroma far too
// much; measured on data/frames, luma 8 : chroma 1 is best (1:1 and inverse variance are worse).
constexpr double kLumaWeight = 8.0;
// ... but only where luma steps clearly: red paper against a background of about its own
// brightness gives a luma step far smaller than the chroma one (green felt: 19 against 146), and
// there luma's noise and anything dark crossing the edge outweigh chroma's coarseness. The luma
// weight ramps in between these ratios of luma to chroma step (red on a dark pulley: ~0.31,
// on the white platform: ~1).
constexpr double kLumaRatioOff = 0.15, kLumaRatioFull = 0.25;
constexpr int kMinInliers = 8;
constexpr double kMaxAsymmetry = 0.12;  // mean |q(d+x) + q(d-x) - 1| of an accepted profile

double median_inplace(std::vector<double>& v, std::size_t n) {
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(n));
  return *mid;
}

// Weighted total least squares line through pts[0..n) (weights w).
bool fit_tls(const std::vector<Point2>& pts, const std::vector<double>& w, std::size_t n, Line& l) {
  double sw = 0, mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sw += w[i];
    mx += w[i] * pts[i].x;
    my += w[i] * pts[i].y;
  }
  if (sw <= 0) return false;
  mx /= sw;
  my /= sw;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = pts[i].x - mx, dy = pts[i].y - my;
    sxx += w[i] * dx * dx;
    sxy += w[i] * dx * dy;
    syy += w[i] * dy * dy;
  }
  // Normal = eigenvector of the smaller eigenvalue of the scatter matrix.
  const double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);  // direction of the line
  l.nx = -std::sin(theta);
  l.ny = std::cos(theta);
  l.c = l.nx * mx + l.ny * my;
  return true;
}

// Robust line (Tukey biweight, IRLS). Returns the robust sigma and inlier count.
bool fit_line_robust(RefineScratch& s, std::size_t n, Line& l, double& sigma, int& inliers) {
  if (n < static_cast<std::size_t>(kMinInliers)) return false;
  std::fill(s.w.begin(), s.w.begin() + static_cast<std::ptrdiff_t>(n), 1.0);
  if (!fit_tls(s.pts, s.w, n, l)) return false;
  sigma = 0;
  for (int it = 0; it < 8; ++it) {
    for (std::size_t i = 0; i < n; ++i) {
      s.res[i] = l.nx * s.pts[i].x + l.ny * s.pts[i].y - l.c;
      s.tmp[i] = std::abs(s.res[i]);
    }
    sigma = std::max(1.4826 * median_inplace(s.tmp, n), 0.01);
    const double c = 4.685 * sigma;
    inliers = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = s.res[i] / c;
      s.w[i] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      if (s.w[i] > 0) ++inliers;
    }
    if (inliers < kMinInliers || !fit_tls(s.pts, s.w, n, l)) return false;
  }
  return true;
}

// Straight-line trend v(t) = a + b t through (t_i, v_i), refitted once without 3-sigma outliers
// (a cable across the landmark spoils the levels of a few profiles).
void fit_trend(const std::vector<double>& t, const std::vector<double>& v, std::size_t n, std::vector<double>& tmp,
               double& a, double& b) {
  auto fit = [&](double lo_a, double lo_b, double limit) {
    double s = 0, st = 0, sv = 0, stt = 0, stv = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (limit > 0 && std::abs(v[i] - (lo_a + lo_b * t[i])) > limit) continue;
      s += 1, st += t[i], sv += v[i], stt += t[i] * t[i], stv += t[i] * v[i];
    }
    const double det = s * stt - st * st;
    if (s < 2 || std::abs(det) < 1e-12) {
      a = s > 0 ? sv / s : 0;
      b = 0;
      return;
    }
    b = (s * stv - st * sv) / det;
    a = (sv - b * st) / s;
  };
  fit(0, 0, 0);
  for (std::size_t i = 0; i < n; ++i) tmp[i] = std::abs(v[i] - (a + b * t[i]));
  const double mad = 1.4826 * median_inplace(tmp, n);
  fit(a, b, std::max(3 * mad, 1.0));
}

// Integral of the piecewise-linear profile e sampled at d_i = -R + i h, from prefix sums of its
// trapezoids (P[i] = integral from -R to d_i): O(1) per window instead of a loop over samples.
struct ProfileIntegral {
  const double* e;
  const double* P;
  int K;
  double R;
  double at(double x) const {  // integral from -R to x, x in [-R, R]
    const double u = (x + R) / kStepAcross;
    const int i = std::clamp(static_cast<int>(u), 0, K - 2);
    const double f = u - i;
    return P[i] + kStepAcross * f * (e[i] + 0.5 * f * (e[i + 1] - e[i]));
  }
  // Integral over [lo, hi] of q = (e - out) / (in - out).
  double q_area(double lo, double hi, double in, double out) const {
    return ((at(hi) - at(lo)) - out * (hi - lo)) / (in - out);
  }
};

// Edge position along the profile: first the area over the whole profile, then the area over a
// window of half width w re-centred on the estimate. For any symmetric blur the area over a
// window centred on the edge is exactly w, so the fixed point is unbiased, while the noise of
// samples far from the edge (texture, sensor noise) no longer enters.
bool locate_edge(const double* e, int K, double R, double in, double out, double w, double& d) {
  constexpr int kMaxK = 128;  // edge_window_px <= 10: K <= 69
  if (K > kMaxK) return false;
  double P[kMaxK];
  P[0] = 0;
  for (int i = 1; i < K; ++i) P[i] = P[i - 1] + 0.5 * kStepAcross * (e[i - 1] + e[i]);
  const ProfileIntegral I{e, P, K, R};
  d = -R + I.q_area(-R, R, in, out);
  for (int it = 0; it < 3; ++it) {
    const double lo = d - w, hi = d + w;
    if (lo < -R || hi > R) return false;
    d = lo + I.q_area(lo, hi, in, out);
  }
  if (!(d > -R + 1 && d < R - 1)) return false;
  // A clean blurred step is point-symmetric about its edge: q(d + x) + q(d - x) = 1. A cable or a
  // speck near the edge breaks that; such profiles are dropped before the line fit.
  const double inv = 1.0 / (in - out);
  auto q = [&](double x) {
    const double u = (x + R) / kStepAcross;
    const int i = std::clamp(static_cast<int>(u), 0, K - 2);
    const double f = u - i;
    return ((e[i] + f * (e[i + 1] - e[i])) - out) * inv;
  };
  double asym = 0;
  int n = 0;
  for (double x = kStepAcross; d + x <= R && d - x >= -R; x += kStepAcross, ++n) asym += std::abs(q(d + x) + q(d - x) - 1);
  return n > 0 && asym / n < kMaxAsymmetry;
}

template <class Signal>
bool one_pass(const Signal& sig, const std::array<Point2, 4>& quad, double R, double half_window, double level_reach,
              double step_along, double min_contrast, bool sides_optional,
              const CameraIntrinsics* cam, RefineScratch& s, std::array<Line, 4>& lines, SquareFit& out) {
  const int K = static_cast<int>(std::lround(2 * R / kStepAcross)) + 1;
  out.samples = 0;
  out.inliers = 0;
  double sigma_sum = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 a = quad[k], b = quad[(k + 1) % 4];
    const double L = std::hypot(b.x - a.x, b.y - a.y);
    if (!(L > 4 * R)) return false;
    const double ux = (b.x - a.x) / L, uy = (b.y - a.y) / L;
    const double nx = uy, ny = -ux;  // outward for TL, TR, BR, BL on screen
    const double margin = R + 2;
    // Profiles across the edge (stored: their levels are fitted along the side first).
    std::size_t np = 0;
    const std::size_t max_profiles = std::min(s.pts.size(), s.prof.size() / static_cast<std::size_t>(K));
    // First level sample: d = -level_reach - 0.5 .. -level_reach + 0.5.
    const int level_i = std::max(0, static_cast<int>(std::lround((R - level_reach - 0.5) / kStepAcross)));
    for (double t = margin; t <= L - margin && np < max_profiles; t += step_along) {
      const double bx = a.x + ux * t, by = a.y + uy * t;
      double* e = s.prof.data() + np * static_cast<std::size_t>(K);
      // Both ends (padded by 1e-3 px against rounding) inside the signal's box: so is every sample
      // between them, which are then read unchecked.
      const double d_lo = -R - 1e-3, d_hi = -R + (K - 1) * kStepAcross + 1e-3;
      double unused;
      if (!sig.sample(bx + nx * d_lo, by + ny * d_lo, unused) || !sig.sample(bx + nx * d_hi, by + ny * d_hi, unused)) continue;
      for (int i = 0; i < K; ++i) {
        const double d = -R + i * kStepAcross;
        e[i] = sig.at(bx + nx * d, by + ny * d);
      }
      s.prof_t[np] = t;
      // Levels just beyond the centred window, not at the profile's far ends: nearby dark parts
      // (a pulley's rim a few px outside a landmark's corner) must not enter them.
      s.prof_in[np] = (e[level_i] + e[level_i + 1] + e[level_i + 2]) / 3;
      s.prof_out[np] = (e[K - 1 - level_i] + e[K - 2 - level_i] + e[K - 3 - level_i]) / 3;
      ++np;
    }
    // A side without a usable step: fatal for the primary signal; for luma (sides_optional) the
    // side keeps its chroma line (contrast 0 gives it no weight in the merge).
    out.contrast[k] = 0;
    if (np < static_cast<std::size_t>(kMinInliers)) {
      if (sides_optional) continue;
      return false;
    }
    double ia, ib, oa, ob;
    fit_trend(s.prof_t, s.prof_in, np, s.tmp, ia, ib);
    fit_trend(s.prof_t, s.prof_out, np, s.tmp, oa, ob);
    const double t_mid = 0.5 * L;
    out.contrast[k] = std::abs((ia + ib * t_mid) - (oa + ob * t_mid));
    std::size_t n = 0;
    for (std::size_t j = 0; j < np; ++j) {
      const double t = s.prof_t[j];
      const double in = ia + ib * t, outv = oa + ob * t;
      const double contrast = in - outv;
      if (!(std::abs(contrast) > min_contrast)) continue;
      // A profile whose own levels disagree with the side's is crossed by something: skip it.
      // (The luma step is negative on a light background: compare with its magnitude.)
      const double tol = 0.35 * std::abs(contrast);
      if (std::abs(s.prof_in[j] - in) > tol || std::abs(s.prof_out[j] - outv) > tol) continue;
      const double* e = s.prof.data() + j * static_cast<std::size_t>(K);
      double d_edge;
      if (!locate_edge(e, K, R, in, outv, half_window, d_edge)) continue;
      Point2 p{a.x + ux * t + nx * d_edge, a.y + uy * t + ny * d_edge};
      if (cam) p = cam->undistort(p);
      s.pts[n++] = p;
    }
    out.samples += static_cast<int>(np);
    double sigma = 0;
    int inl = 0;
    if (!fit_line_robust(s, n, lines[k], sigma, inl)) {
      if (!sides_optional) return false;
      out.contrast[k] = 0;
      continue;
    }
    // Keep the normal pointing outward (the TLS fit leaves its sign free).
    if (lines[k].nx * nx + lines[k].ny * ny < 0) {
      lines[k].nx = -lines[k].nx;
      lines[k].ny = -lines[k].ny;
      lines[k].c = -lines[k].c;
    }
    out.inliers += inl;
    out.line_sigma_px[k] = sigma / std::sqrt(static_cast<double>(inl));
    sigma_sum += sigma;
  }
  out.edge_sigma_px = sigma_sum / 4;
  return true;
}

}  // namespace

void RefineScratch::reserve(std::size_t n) {
  pts.resize(n);
  prof_t.resize(n);
  prof.resize(n * 48);
  prof_in.resize(n);
  prof_out.resize(n);
  res.resize(n);
  tmp.resize(n);
  w.resize(n);
}

bool intersect(const Line& a, const Line& b, Point2& p) {
  const double det = a.nx * b.ny - a.ny * b.nx;
  if (std::abs(det) < 1e-9) return false;
  p.x = (a.c * b.ny - a.ny * b.c) / det;
  p.y = (a.nx * b.c - a.c * b.nx) / det;
  return true;
}

// Corners, centre and side statistics from the four lines.
bool finish_geometry(const std::array<Line, 4>& lines, const CameraIntrinsics* cam, SquareFit& out) {
  out.lines = lines;
  for (std::size_t k = 0; k < 4; ++k) {
    if (!intersect(lines[(k + 3) % 4], lines[k], out.corners_ideal[k])) return false;
    out.corners_px[k] = cam ? cam->distort(out.corners_ideal[k]) : out.corners_ideal[k];
  }
  const Point2* c = out.corners_ideal.data();
  Line a{c[2].y - c[0].y, c[0].x - c[2].x, 0}, b{c[3].y - c[1].y, c[1].x - c[3].x, 0};
  a.c = a.nx * c[0].x + a.ny * c[0].y;
  b.c = b.nx * c[1].x + b.ny * c[1].y;
  if (!intersect(a, b, out.center_ideal)) return false;
  out.center_px = cam ? cam->distort(out.center_ideal) : out.center_ideal;
  double smin = 1e18, smax = 0, ssum = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 p = c[k], q = c[(k + 1) % 4];
    const double side = std::hypot(q.x - p.x, q.y - p.y);
    smin = std::min(smin, side);
    smax = std::max(smax, side);
    ssum += side;
  }
  out.side_px = ssum / 4;
  out.side_ratio = smax / std::max(smin, 1e-9);
  return true;
}

template <class Signal>
void refine_merge(const Signal& sig, const SquareFit& first, double window_px, const CameraIntrinsics* cam,
                  RefineScratch& scratch, SquareFit& out, double step_along_px) {
  out = first;
  SquareFit second;
  std::array<Line, 4> lines;
  if (!one_pass(sig, first.corners_px, window_px + 3, window_px, window_px + 1, step_along_px, kMinLumaContrast, true, cam, scratch, lines, second)) return;
  std::array<Line, 4> merged = first.lines;
  for (std::size_t k = 0; k < 4; ++k) {
    Line b = lines[k];
    const Line& a = first.lines[k];
    if (a.nx * b.nx + a.ny * b.ny < 0) b = {-b.nx, -b.ny, -b.c};
    // Two measurements of one line, weighted by the signals' reliability (see kLumaWeight).
    const double sa = first.line_sigma_px[k], sb = second.line_sigma_px[k];
    const double ratio = second.contrast[k] / std::max(first.contrast[k], 1e-9);
    const double wa = 1.0, wb = kLumaWeight * std::clamp((ratio - kLumaRatioOff) / (kLumaRatioFull - kLumaRatioOff), 0.0, 1.0);
    if (wb <= 0) continue;  // merged[k] = the chroma line
    double nx = wa * a.nx + wb * b.nx, ny = wa * a.ny + wb * b.ny;
    const double norm = std::hypot(nx, ny);
    nx /= norm;
    ny /= norm;
    // Offsets compared at a common point (the first line's foot point) so the normals may differ.
    const Point2 foot{a.nx * a.c, a.ny * a.c};
    const double ca = nx * foot.x + ny * foot.y;
    const double cb = ca + (b.c - (b.nx * foot.x + b.ny * foot.y));
    merged[k] = {nx, ny, (wa * ca + wb * cb) / (wa + wb)};
    // Sigma of the weighted mean of two independent estimates.
    out.line_sigma_px[k] = std::hypot(wa * sa, wb * sb) / (wa + wb);
  }
  if (!finish_geometry(merged, cam, out)) out = first;
}

template <class Signal>
bool refine_square(const Signal& sig, const std::array<Point2, 4>& coarse, double window_px,
                   const CameraIntrinsics* cam, RefineScratch& scratch, SquareFit& out, bool fine_only,
                   double fine_step_px) {
  if (scratch.pts.size() < 4096) scratch.reserve(4096);
  std::array<Point2, 4> quad = coarse;
  std::array<Line, 4> lines;
  // Pass 1 from the coarse corners (a few px off) with longer profiles; pass 2 from pass 1.
  // Pass 2's profiles are centred on pass 1's lines (within ~0.1 px), so its levels are taken
  // right beyond the window.
  const double reach[2] = {window_px + 7, window_px + 3};
  const double level_reach[2] = {window_px + 6, window_px + 1};
  const double steps[2] = {2.0, fine_step_px};
  for (int pass = fine_only ? 1 : 0; pass < 2; ++pass) {
    if (!one_pass(sig, quad, reach[pass], window_px, level_reach[pass], steps[pass], kMinContrast, false, cam, scratch, lines, out)) {
      return false;
    }
    if (!finish_geometry(lines, cam, out)) return false;
    quad = out.corners_px;
  }
  return true;
}

template bool refine_square<CrSignal>(const CrSignal&, const std::array<Point2, 4>&, double,
                                      const CameraIntrinsics*, RefineScratch&, SquareFit&, bool, double);
template void refine_merge<LumaSignal>(const LumaSignal&, const SquareFit&, double, const CameraIntrinsics*,
                                       RefineScratch&, SquareFit&, double);
template void refine_merge<BgrLumaSignal>(const BgrLumaSignal&, const SquareFit&, double, const CameraIntrinsics*,
                                          RefineScratch&, SquareFit&, double);
template bool refine_square<BgrSignal>(const BgrSignal&, const std::array<Point2, 4>&, double,
                                       const CameraIntrinsics*, RefineScratch&, SquareFit&, bool, double);

}  // namespace cdpr::vision::detail
