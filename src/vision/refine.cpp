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
// ... and on coarse chroma only where luma kept about as many of the profiles it sampled on the
// side as excess red did: where something beside the edge spoils most luma profiles (a dark
// block a px or two beyond the side: paper -> a thin light band -> dark, all inside the luma
// window), the few that pass the clean-transition tests are not clean either (on random scenes
// a side's luma-chroma disagreement at its middle: median 0.19 px where luma kept 10-20 % of its
// profiles, 0.03 px where it kept over 90 %; a tilted scene's effector 0.26 mm off at 5.6 sigma
// from one such side). The luma weight ramps in between these ratios of the two kept shares.
constexpr double kLumaKeptOff = 0.2, kLumaKeptFull = 0.5;
// ... but an excess-red line whose own 1-sigma nears this (texture or clutter on that side
// too; a clean side's is 0.01-0.03 px) is no better than luma's few profiles: luma's weight
// comes back with (sigma / this)^2.
constexpr double kLooseChromaPx = 0.1;
// The 8 : 1 is the ratio of the two lines' error floors on coarse chroma (JPEG's correlated
// errors, which their spreads miss), not of their noise: where a side's noise is well above that
// floor (3-5 DN of sensor noise on a blurred edge, where luma's step is the weaker one), each
// line's error is its noise plus its floor, and luma's weight is the ratio of those two
// variances, at most 8 : 1. Luma's floor kLumaFloorPx, chroma's sqrt(8) times it (random scenes:
// corner RMS at q85 0.152 -> 0.148 px on the seeds measured, 0.154 -> 0.145 px on others; 0.03
// to 0.06 px do about as well, 0.09 px keeps half of that). On data/frames' noisy category
// (q70, whose coarse chroma has a higher floor) the 8 : 1 was better: a floor of 0.15 px keeps it
// there, this one costs it 0.084 -> 0.089 px.
constexpr double kLumaFloorPx = 0.06;
// The 8 : 1 rule is for coarse chroma. Full-resolution chroma (an uncompressed BGR image) has no
// correlated errors beyond its spread, and excess red steps 3x more than luma on a dark pulley,
// so there the lines are weighted by their inverse variances (capped at 8 : 1): on noisy renders
// luma's 8 : 1 tilted the pulley landmarks' lines by 2 mrad (0.07 px at the corners).
// Ratio of chroma's to luma's edge slope from which chroma counts as full resolution (ramp).
constexpr double kSharpCoarse = 0.92, kSharpFull = 0.97;
constexpr int kMinInliers = 8;
constexpr double kErrorCorrelationPx = 8.0;  // a JPEG block, samples of the signal's grid
// Edge points spread wider than this (robust sigma, px) about a side's line may be two edges.
constexpr double kSplitSigmaPx = 0.3;
constexpr double kMaxAsymmetry = 0.12;  // mean |q(d+x) + q(d-x) - 1| of an accepted profile
constexpr double kMaxPlateau = 0.15;    // |mean q - level| just beyond a profile's levels
constexpr double kMaxPlateauCoarse = 0.3;  // the same on a subsampled chroma grid
constexpr double kRereadPx = 0.25;  // an edge that moved farther re-reads its levels
constexpr std::size_t kLevelNeighbours = 3;  // per side along the side, for a profile's levels
// Profile levels are read this many blur sigmas from the edge (at least the edge window), at
// most kMaxLevelPx (fine_reach() makes the fine pass's profiles long enough for that).
constexpr double kLevelSigmas = 2.2, kMaxLevelPx = 4.0;

double median_inplace(std::vector<double>& v, std::size_t n) {
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(n));
  return *mid;
}

// Weighted total least squares line through pts[0..n) (weights w).
bool fit_tls(const std::vector<Point2>& pts, const std::vector<double>& w, std::size_t n, Line& l) {
  if (n == 0) return false;
  // One pass of moments about the first point (an edge point: the spread about it is that of
  // the side, so centring afterwards loses no precision that matters).
  const double x0 = pts[0].x, y0 = pts[0].y;
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = pts[i].x - x0, dy = pts[i].y - y0, wi = w[i];
    sw += wi;
    sx += wi * dx;
    sy += wi * dy;
    sxx += wi * dx * dx;
    sxy += wi * dx * dy;
    syy += wi * dy * dy;
  }
  if (sw <= 0) return false;
  const double ax = sx / sw, ay = sy / sw;
  const double mx = x0 + ax, my = y0 + ay;
  sxx -= sx * ax;
  sxy -= sx * ay;
  syy -= sy * ay;
  // Normal = eigenvector of the smaller eigenvalue of the scatter matrix. The line's direction
  // is theta = atan2(2 sxy, sxx - syy) / 2 in (-pi/2, pi/2]; its cosine and sine by half-angle
  // formulas (no trigonometric calls: this runs ~30 times per landmark), each from the better
  // conditioned of the two, the sign as atan2 gives it.
  const double a = sxx - syy, b = 2 * sxy, r = std::sqrt(a * a + b * b);
  double cos_t = 1, sin_t = 0;
  if (r > 0) {
    if (a >= 0) {
      cos_t = std::sqrt(0.5 * (1 + a / r));
      sin_t = b / (2 * r * cos_t);
    } else {
      sin_t = std::copysign(std::sqrt(0.5 * (1 - a / r)), b);
      cos_t = b / (2 * r * sin_t);
    }
  }
  l.nx = -sin_t;
  l.ny = cos_t;
  l.c = l.nx * mx + l.ny * my;
  return true;
}

// Robust line (Tukey biweight, IRLS). Returns the robust sigma and inlier count.
// Each point's base weight is s.bw[i] (its inverse variance, relative), times its Tukey weight.
// A side whose edge points split into two lines (the landmark's edge and another one nearby that
// some profiles took for it) gives a spread Tukey's scale takes in whole: the line lands between
// them. Then the densest kModeWindowPx band of residuals is taken as the side's edge, and the fit
// restarts from its points only. Returns false when there is no such band (a plain noisy side).
bool restart_on_mode(RefineScratch& s, std::size_t n, Line& l) {
  constexpr double kModeWindowPx = 0.4;
  for (std::size_t i = 0; i < n; ++i) s.tmp[i] = s.res[i];
  std::sort(s.tmp.begin(), s.tmp.begin() + static_cast<std::ptrdiff_t>(n));
  std::size_t best = 0, best_lo = 0;
  for (std::size_t lo = 0, hi = 0; lo < n; ++lo) {
    while (hi < n && s.tmp[hi] - s.tmp[lo] <= kModeWindowPx) ++hi;
    if (hi - lo > best) best = hi - lo, best_lo = lo;
  }
  const double centre = 0.5 * (s.tmp[best_lo] + s.tmp[best_lo + best - 1]);
  if (best < static_cast<std::size_t>(kMinInliers) || 2 * best < n || std::abs(centre) < 0.25) return false;
  for (std::size_t i = 0; i < n; ++i) s.w[i] = std::abs(s.res[i] - centre) <= kModeWindowPx ? s.bw[i] : 0.0;
  return fit_tls(s.pts, s.w, n, l);
}

bool fit_line_robust(RefineScratch& s, std::size_t n, Line& l, double& sigma, int& inliers) {
  if (n < static_cast<std::size_t>(kMinInliers)) return false;
  std::copy(s.bw.begin(), s.bw.begin() + static_cast<std::ptrdiff_t>(n), s.w.begin());
  if (!fit_tls(s.pts, s.w, n, l)) return false;
  sigma = 0;
  bool restarted = false;
  for (int it = 0; it < 8; ++it) {
    for (std::size_t i = 0; i < n; ++i) {
      s.res[i] = l.nx * s.pts[i].x + l.ny * s.pts[i].y - l.c;
      s.tmp[i] = std::abs(s.res[i]);
    }
    sigma = std::max(1.4826 * median_inplace(s.tmp, n), 0.01);
    if (!restarted && sigma > kSplitSigmaPx) {
      restarted = true;
      if (restart_on_mode(s, n, l)) {
        it = -1;  // IRLS afresh from the dominant edge's line
        continue;
      }
    }
    const double c = 4.685 * sigma;
    inliers = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = s.res[i] / c;
      s.w[i] = std::abs(u) < 1 ? s.bw[i] * (1 - u * u) * (1 - u * u) : 0.0;
      if (s.w[i] > 0) ++inliers;
    }
    const Line before = l;
    if (inliers < kMinInliers || !fit_tls(s.pts, s.w, n, l)) return false;
    // Converged: the line moved by less than 1e-4 px (offset) and 1e-7 rad (< 1e-5 px at a
    // corner): ~1000x below the edge noise, and the next steps would move it less still. (Fewer
    // iterations than a 1e-6 px limit: the IRLS was about a sixth of tracking's time.)
    if (std::abs(l.c - before.c) < 1e-4 && std::abs(l.nx - before.nx) + std::abs(l.ny - before.ny) < 1e-7) break;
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

// A profile across an edge: samples e[i] at normal distances d_i = d0 + i h (outward), read
// as the piecewise-linear function through them. Its integral comes from prefix sums of the
// trapezoids (P[i] = integral from d0 to d_i): O(1) per window instead of a loop over samples.
struct Profile {
  const double* e;
  const double* P;
  int K;
  double d0, h, inv_h;
  // Callers stay within [d0, d0 + (K - 1) h], so u >= 0 and only the top end needs a clamp.
  double value(double x) const {
    const double u = (x - d0) * inv_h;
    const int i = std::min(static_cast<int>(u), K - 2);
    const double f = u - i;
    return e[i] + f * (e[i + 1] - e[i]);
  }
  double at(double x) const {  // integral from d0 to x
    const double u = (x - d0) * inv_h;
    const int i = std::min(static_cast<int>(u), K - 2);
    const double f = u - i;
    return P[i] + h * f * (e[i] + 0.5 * f * (e[i + 1] - e[i]));
  }
  // Integral over [lo, hi] of q = (e - out) / (in - out), given inv_c = 1 / (in - out) (a
  // multiplication: the division was on the critical path of every window iteration).
  double q_area(double lo, double hi, double out, double inv_c) const {
    return ((at(hi) - at(lo)) - out * (hi - lo)) * inv_c;
  }
};

// Edge position along the profile (which covers at least [-R, R]): first the area over
// [-R, R], then the area over a window of half width w re-centred on the estimate. For any
// symmetric blur the area over a window centred on the edge is exactly w, so the fixed point is
// unbiased, while the noise of samples far from the edge (texture, sensor noise) no longer enters.
bool locate_edge(const double* e, int K, double d0, double h, double R, double in, double out, double w, double& d,
                 double& slope) {
  constexpr int kMaxK = 128;
  if (K > kMaxK || K < 2) return false;
  double P[kMaxK];
  P[0] = 0;
  for (int i = 1; i < K; ++i) P[i] = P[i - 1] + 0.5 * h * (e[i - 1] + e[i]);
  const Profile I{e, P, K, d0, h, 1.0 / h};
  const double inv = 1.0 / (in - out);
  d = -R + I.q_area(-R, R, out, inv);
  for (int it = 0; it < 3; ++it) {
    const double lo = d - w, hi = d + w;
    if (lo < -R || hi > R) return false;
    const double next = lo + I.q_area(lo, hi, out, inv);
    // Each step shrinks the error ~5x or better (w covers most of the blur), so after a step
    // below 1e-3 px the next would move d < 2e-4 px, far below any edge's noise (with 1e-4 the
    // loop ran its third step on almost every profile; tracking is ~5 % faster with 1e-3).
    const bool settled = std::abs(next - d) < 1e-3;
    d = next;
    if (settled) break;
  }
  if (!(d > -R + 1 && d < R - 1)) return false;
  // Mean slope of q over the edge's central 2 px: how sharp the signal is (see refine_merge).
  slope = ((I.value(d - 1) - out) - (I.value(d + 1) - out)) * inv / 2;
  // A clean blurred step is point-symmetric about its edge: q(d + x) + q(d - x) = 1. A cable or a
  // speck near the edge breaks that; such profiles are dropped before the line fit.
  // Checked every 0.5 px, or every half sample where samples are sparser (the interpolant is
  // linear between samples).
  const double step = std::max(kStepAcross, 0.5 * h);
  // Only samples within the window and the levels' reach (w + 1.5 px) move the estimate; what
  // lies beyond need not be symmetric.
  const double reach = std::min(R - std::abs(d), w + 1.5);
  const double two_out = 2 * out;
  double asym = 0;
  int n = 0;
  for (double x = step; x <= reach; x += step, ++n) {
    asym += std::abs((I.value(d + x) + I.value(d - x) - two_out) * inv - 1);
  }
  return n > 0 && asym / n < kMaxAsymmetry;
}

// Local levels (the fine pass). A profile's levels are read at d -+ r from its own edge estimate
// d, r beyond the side's blur: for a point-symmetric blur, levels read at symmetric distances
// keep q point-symmetric about the edge, so the area's fixed point is the edge, and nothing
// farther than r + 0.5 px from the edge (plus the blur's reach) enters it: a bar, a disk's rim, a
// texture or a light step beyond the transition moves neither the levels nor the area, unlike
// levels fitted along the whole side. Each level is the median of that level over the profile and
// its kLevelNeighbours neighbours on either side along the side (they share its surroundings
// within a few px, and the median keeps a change of surroundings sharp), which averages the noise
// of single samples. Three rounds of levels and area from the previous line (d = 0); a profile
// still moving after three rounds has levels on a slope and is dropped.
struct LocalProfile {
  const double* e;
  int K;
  double d0, h;
  double lo_end() const { return d0; }
  double hi_end() const { return d0 + (K - 1) * h; }
  bool covers(double a, double b) const { return a >= lo_end() && b <= hi_end(); }
  double value(double x) const {
    const double u = (x - d0) / h;
    const int i = std::clamp(static_cast<int>(u), 0, K - 2);
    const double f = u - i;
    return e[i] + f * (e[i + 1] - e[i]);
  }
  double level(double c) const { return (value(c - 0.5) + value(c) + value(c + 0.5)) / 3; }
};

// Fixed point of the area method for given levels, from d (the window +-w must stay inside);
// P: the profile's prefix sums (see Profile).
bool area_fixed_point(const LocalProfile& p, const double* P, double in, double out, double w, double& d) {
  if (p.K < 2 || in == out) return false;
  const Profile I{p.e, P, p.K, p.d0, p.h, 1.0 / p.h};
  const double inv_c = 1.0 / (in - out);
  for (int it = 0; it < 8; ++it) {
    if (!(d - w > p.lo_end() && d + w < p.hi_end())) return false;
    const double next = (d - w) + I.q_area(d - w, d + w, out, inv_c);
    const bool done = std::abs(next - d) < 2e-3;  // the next step would move it < 5e-4 px
    d = next;
    if (done) return true;
  }
  return false;
}

// Is the transition at d clean? Point-symmetric about d within the levels' span (a cable, a speck
// or a texture inside it breaks that), and level for another px beyond each level (else
// something else starts right after the transition and its blur enters the levels).
// `level_noise`: the 1-sigma of one level reading on this side (signal units); the tolerances
// grow with it, so a noisy or heavily compressed signal is not taken for clutter.
bool clean_transition(const LocalProfile& p, double d, double in, double out, double span, double level_noise,
                      double& slope) {
  if (!p.covers(d - span - 1.0, d + span + 1.0)) return false;
  const double inv = 1.0 / (in - out);
  slope = ((p.value(d - 1) - out) - (p.value(d + 1) - out)) * inv / 2;
  const double step = std::max(kStepAcross, 0.5 * p.h);
  double asym = 0;
  int n = 0;
  for (double x = step; x <= span; x += step, ++n) asym += std::abs((p.value(d + x) + p.value(d - x) - 2 * out) * inv - 1);
  const double noise_q = level_noise / std::abs(in - out);
  if (!(n > 0 && asym / n < std::max(kMaxAsymmetry, 2 * noise_q))) return false;
  double q_out = 0, q_in = 0;
  for (int i = 0; i < 3; ++i) {  // mean q over the px past each level
    const double x = span + 1.0 / 6 + i / 3.0;
    q_out += (p.value(d + x) - out) * inv / 3;
    q_in += (p.value(d - x) - out) * inv / 3;
  }
  // JPEG's 4:2:0 chroma rings by 10-20 % of a weak step for several samples (its 16 px blocks
  // quantise a dim red coarsely): on a coarse grid the plateau may only be roughly level.
  const double tol = std::max(p.h > 1.5 ? kMaxPlateauCoarse : kMaxPlateau, 3 * noise_q);
  return std::abs(q_out) < tol && std::abs(q_in - 1) < tol;
}

double median_of(const double* v, const unsigned char* ok, std::size_t lo, std::size_t hi, double* tmp) {
  // At most 2 kLevelNeighbours + 1 values: insertion sort beats nth_element's set-up here.
  std::size_t m = 0;
  for (std::size_t i = lo; i < hi; ++i) {
    if (!ok[i]) continue;
    const double x = v[i];
    std::size_t k = m++;
    for (; k > 0 && tmp[k - 1] > x; --k) tmp[k] = tmp[k - 1];
    tmp[k] = x;
  }
  return m == 0 ? 0.0 : tmp[m / 2];
}

// The blur of a side, px: per profile the spread (square root of the second moment) of the
// main lobe of its differences (the samples around the steepest step, while they keep its sign
// and 10 % of its size), which needs no levels; the median over every 3rd profile of the side.
// For a Gaussian blur of sigma s it is sqrt(s^2 + 1/12 + 1/12) (pixels and differences).
double side_blur_sigma(RefineScratch& s, std::size_t np, int stride, double h) {
  std::size_t m = 0;
  for (std::size_t j = 0; j < np; j += 3) {
    const double* e = s.prof.data() + j * static_cast<std::size_t>(stride);
    const int K = s.prof_k[j];
    int imax = 0;
    double gmax = 0;
    for (int i = 0; i + 1 < K; ++i) {
      const double g = e[i + 1] - e[i];
      if (std::abs(g) > std::abs(gmax)) gmax = g, imax = i;
    }
    if (gmax == 0) continue;
    int lo = imax, hi = imax;
    auto in_lobe = [&](int i) { const double g = e[i + 1] - e[i]; return g * gmax > 0 && std::abs(g) > 0.1 * std::abs(gmax); };
    while (lo > 0 && in_lobe(lo - 1)) --lo;
    while (hi + 2 < K && in_lobe(hi + 1)) ++hi;
    double sw = 0, sx = 0, sxx = 0;
    for (int i = lo; i <= hi; ++i) {
      const double g = std::abs(e[i + 1] - e[i]), x = (i + 0.5) * h;
      sw += g, sx += g * x, sxx += g * x * x;
    }
    const double mean = sx / sw;
    s.tmp[m++] = std::sqrt(std::max(sxx / sw - mean * mean, 0.0));
  }
  return m > 0 ? median_inplace(s.tmp, m) : 1.0;
}

// Half length of a fine pass's profiles: an edge up to `max_shift` from the start, its levels up
// to kMaxLevelPx beyond and their span, and the plateau test's px past them.
double fine_reach(double window_px, double max_shift) {
  return max_shift + std::max(window_px, kMaxLevelPx) + 1.5 + 0.1;
}

// The mean of a profile over [c - 0.5, c + 0.5] (three samples of its interpolant): a level.
[[gnu::always_inline]] inline double level_at(const double* e, int K, double d0, double h, double c) {
  return LocalProfile{e, K, d0, h}.level(c);
}

// The profiles of a side whose located edge (locate_side_local) has a clean transition: their
// indices (s.prof_k2[0..n)) and base weights (s.bw: contrast squared); the sum of the slopes of
// every located edge and their count.
void keep_clean_profiles(RefineScratch& s, std::size_t np, int stride, double h, double r, double level_noise,
                         std::size_t& n, double& slope_sum, std::size_t& slope_n) {
  const std::size_t st = static_cast<std::size_t>(stride);
  auto prof = [&](std::size_t j) { return LocalProfile{s.prof.data() + j * st, s.prof_k[j], s.prof_d0[j], h}; };
  n = 0;
  slope_sum = 0;
  slope_n = 0;
  for (std::size_t j = 0; j < np; ++j) {
    double slope;
    // Still moving after three rounds: its levels lie on a slope (a blur wider than r, clutter).
    if (!s.prof_ok[j] || s.prof_move[j] > kRereadPx) continue;
    const bool clean = clean_transition(prof(j), s.prof_d[j], s.lev_in[j], s.lev_out[j], r + 0.5, level_noise, slope);
    // The side's sharpness from every profile whose edge was located, clean or not: the edge
    // tests pass the noisy profiles that happen to look steep more often than the others (luma
    // at 3-5 DN noise on a 36 DN step: 1.15-1.3x as steep as its excess red, kept alone).
    const LocalProfile p = prof(j);
    const double d = s.prof_d[j];
    slope_sum += ((p.value(d - 1) - s.lev_out[j]) - (p.value(d + 1) - s.lev_out[j])) / (s.lev_in[j] - s.lev_out[j]) / 2;
    ++slope_n;
    if (!clean) continue;
    const double c = s.lev_in[j] - s.lev_out[j];
    s.bw[n] = c * c;
    s.prof_k2[n++] = static_cast<int>(j);
  }
}

// Every profile of a side with local levels (see LocalProfile). Fills s.prof_d (the edge of each
// profile), and for the n accepted ones their indices (s.prof_k2) and base weights (s.bw: the
// contrast squared, their inverse variance).
void locate_side_local(RefineScratch& s, std::size_t np, int stride, double h, double r, double w, double min_contrast,
                       double max_shift, std::size_t& n, double& slope_sum, std::size_t& slope_n) {
  constexpr std::size_t kNb = kLevelNeighbours;
  const std::size_t st = static_cast<std::size_t>(stride);
  auto prof = [&](std::size_t j) { return LocalProfile{s.prof.data() + j * st, s.prof_k[j], s.prof_d0[j], h}; };
  auto read_levels = [&](std::size_t j) {
    const LocalProfile p = prof(j);
    const double d = s.prof_d[j];
    if (!p.covers(d - r - 0.5, d + r + 0.5)) {
      s.prof_ok[j] = 0;
      return;
    }
    s.prof_in[j] = p.level(d - r);
    s.prof_out[j] = p.level(d + r);
  };
  for (std::size_t j = 0; j < np; ++j) {
    s.prof_ok[j] = 1;
    s.prof_d[j] = 0;
    s.prof_move[j] = 1e9;  // every profile reads its levels and locates its edge in round 1
    // Prefix sums of the profile's trapezoids, once: every area below is two look-ups.
    const double* e = s.prof.data() + j * st;
    double* P = s.prof_P.data() + j * st;
    P[0] = 0;
    for (int i = 1; i < s.prof_k[j]; ++i) P[i] = P[i - 1] + 0.5 * h * (e[i - 1] + e[i]);
  }
  double tmp[2 * kNb + 1];
  // Round 1 from the previous line; a profile whose edge moved by more than kRereadPx reads its
  // levels again at its new edge (levels beyond the blur hardly change with d, so the rounds end
  // after one or two; tracking starts up to ~2 px off and may need the third).
  for (int round = 0; round < 3; ++round) {
    bool any = false;
    for (std::size_t j = 0; j < np; ++j) {
      if (s.prof_ok[j] && s.prof_move[j] > kRereadPx) read_levels(j);
    }
    for (std::size_t j = 0; j < np; ++j) {
      if (!s.prof_ok[j] || !(s.prof_move[j] > kRereadPx)) continue;
      any = true;
      const std::size_t lo = j >= kNb ? j - kNb : 0, hi = std::min(np, j + kNb + 1);
      s.lev_in[j] = median_of(s.prof_in.data(), s.prof_ok.data(), lo, hi, tmp);
      s.lev_out[j] = median_of(s.prof_out.data(), s.prof_ok.data(), lo, hi, tmp);
      const double start = s.prof_d[j];
      double d = start;
      const LocalProfile p = prof(j);
      if (!(std::abs(s.lev_in[j] - s.lev_out[j]) > min_contrast) ||
          !area_fixed_point(p, s.prof_P.data() + j * st, s.lev_in[j], s.lev_out[j], w, d) ||
          !(std::abs(d) <= max_shift)) {
        s.prof_ok[j] = 0;
        continue;
      }
      s.prof_d[j] = d;
      s.prof_move[j] = std::abs(d - start);
    }
    if (!any) break;
  }
  // The noise of one level reading: the spread of the profiles' inside levels about their
  // medians (the red paper is the reference: outside, a texture would count as noise).
  // (The mean absolute deviation times sqrt(pi / 2): a median would cost a selection per side.)
  std::size_t m = 0;
  double dev = 0;
  for (std::size_t j = 0; j < np; ++j) {
    if (s.prof_ok[j]) dev += std::abs(s.prof_in[j] - s.lev_in[j]), ++m;
  }
  const double level_noise = m > 0 ? 1.2533 * dev / static_cast<double>(m) : 0.0;
  keep_clean_profiles(s, np, stride, h, r, level_noise, n, slope_sum, slope_n);
}

// Within this angle of an axis a side's profiles run along the signal's grid (columns across a
// near-horizontal side, rows across a near-vertical one): every sample is one stored value, no
// interpolation, half the samples of the 0.5 px normal profile. Along a column a straight blurred
// edge is the same point-symmetric profile, stretched by 1 / |cos|, so it is located as exactly.
constexpr double kGridCos = 0.866;  // cos 30 deg

// One side of the quadrilateral: from corner a, length L, unit direction (ux, uy) and outward
// normal (nx, ny) (outward for TL, TR, BR, BL on screen).
struct SideGeom {
  Point2 a;
  double L, ux, uy, nx, ny;
};

// A side's stored profiles (s.prof etc.): np of them; profile j has s.prof_k[j] samples at normal
// distances d0_j + i h, and its point at distance d is (bx_j, by_j) + d (dir_x, dir_y).
struct SideProfiles {
  std::size_t np = 0;
  double h = kStepAcross, dir_x = 0, dir_y = 0;
};

// Stores the bookkeeping of profile np (its samples are in place) with its levels just beyond
// the centred window, not at the profile's far ends: nearby dark parts (a pulley's rim a few px
// outside a landmark's corner) must not enter them.
void keep_profile(RefineScratch& s, int Kmax, double level_reach, SideProfiles& sp, double t, double bx, double by,
                  double d0, int K) {
  const std::size_t np = sp.np;
  const double* e = s.prof.data() + np * static_cast<std::size_t>(Kmax);
  s.prof_t[np] = t;
  s.prof_bx[np] = bx;
  s.prof_by[np] = by;
  s.prof_d0[np] = d0;
  s.prof_k[np] = K;
  s.prof_in[np] = level_at(e, K, d0, sp.h, -level_reach);
  s.prof_out[np] = level_at(e, K, d0, sp.h, level_reach);
  ++sp.np;
}

// Profiles along the signal's grid (a side within 30 degrees of an axis, see kGridCos): columns
// across a near-horizontal side, rows across a near-vertical one.
template <class Signal>
void sample_grid_profiles(const Signal& sig, const SideGeom& g, double R, double margin, double step_along,
                          double level_reach, int Kmax, std::size_t max_profiles, RefineScratch& s, SideProfiles& sp) {
  const bool horizontal = std::abs(g.ny) >= kGridCos;
  // Along-side axis ax (grid columns for a near-horizontal side), across axis cx.
  const int ax = horizontal ? 0 : 1, cx = 1 - ax;
  const double ua[2] = {g.ux, g.uy}, nn[2] = {g.nx, g.ny}, A[2] = {g.a.x, g.a.y};
  const double gs[2] = {sig.gsx(), sig.gsy()};
  const int gn[2] = {sig.gw(), sig.gh()};
  const double ncx = std::abs(nn[cx]);
  const int sgn = nn[cx] > 0 ? 1 : -1;
  sp.h = ncx / gs[cx];  // normal distance per grid step across
  sp.dir_x = cx == 0 ? sgn / ncx : 0.0;
  sp.dir_y = cx == 1 ? sgn / ncx : 0.0;
  const double h = sp.h;
  const double f0 = A[ax] + ua[ax] * margin, f1 = A[ax] + ua[ax] * (g.L - margin);
  const double g_lo = (std::min(f0, f1) + 0.5) * gs[ax] - 0.5, g_hi = (std::max(f0, f1) + 0.5) * gs[ax] - 0.5;
  const double g_step = std::max(1.0, step_along * std::abs(ua[ax]) * gs[ax]);
  const double Rg = R / h;  // half length of the profile, grid steps
  for (double gg = std::ceil(g_lo); gg <= g_hi && sp.np < max_profiles; gg += g_step) {
    const int gi = static_cast<int>(std::floor(gg + 0.5));
    if (gi < 0 || gi >= gn[ax]) continue;
    const double fa = (gi + 0.5) / gs[ax] - 0.5;  // full-resolution along coordinate
    const double t = (fa - A[ax]) / ua[ax];
    const double fc = A[cx] + ua[cx] * t;         // the coarse line's across coordinate
    const double gc = (fc + 0.5) * gs[cx] - 0.5;
    // Samples from the inside out, covering [-R, R].
    const int lo = static_cast<int>(std::floor(gc - Rg)), hi = static_cast<int>(std::ceil(gc + Rg));
    const int K = hi - lo + 1;
    if (lo < 0 || hi >= gn[cx] || K > Kmax) continue;
    const int r0 = sgn > 0 ? lo : hi;
    const double d0 = sgn > 0 ? (lo - gc) * h : (gc - hi) * h;
    double* e = s.prof.data() + sp.np * static_cast<std::size_t>(Kmax);
    if (ax == 0) {
      for (int i = 0; i < K; ++i) e[i] = sig.grid(gi, r0 + sgn * i);
    } else {
      for (int i = 0; i < K; ++i) e[i] = sig.grid(r0 + sgn * i, gi);
    }
    const double bx = ax == 0 ? fa : fc, by = ax == 0 ? fc : fa;
    keep_profile(s, Kmax, level_reach, sp, t, bx, by, d0, K);
  }
}

// Profiles along the side's normal, interpolated every kStepAcross px (a side far from an axis).
template <class Signal>
void sample_normal_profiles(const Signal& sig, const SideGeom& g, double R, double margin, double step_along,
                            double level_reach, int Kmax, std::size_t max_profiles, RefineScratch& s,
                            SideProfiles& sp) {
  sp.h = kStepAcross;
  sp.dir_x = g.nx;
  sp.dir_y = g.ny;
  for (double t = margin; t <= g.L - margin && sp.np < max_profiles; t += step_along) {
    const double bx = g.a.x + g.ux * t, by = g.a.y + g.uy * t;
    double* e = s.prof.data() + sp.np * static_cast<std::size_t>(Kmax);
    // Both ends (padded by 1e-3 px against rounding) inside the signal's box: so is every
    // sample between them, which are then read unchecked.
    const double d_lo = -R - 1e-3, d_hi = -R + (Kmax - 1) * kStepAcross + 1e-3;
    double unused;
    if (!sig.sample(bx + g.nx * d_lo, by + g.ny * d_lo, unused) || !sig.sample(bx + g.nx * d_hi, by + g.ny * d_hi, unused)) continue;
    for (int i = 0; i < Kmax; ++i) {
      const double d = -R + i * kStepAcross;
      e[i] = sig.at(bx + g.nx * d, by + g.ny * d);
    }
    keep_profile(s, Kmax, level_reach, sp, t, bx, by, -R, Kmax);
  }
}

// Edge points of a side with each profile's own levels next to its transition (see
// LocalProfile), from the previous pass's line (d = 0), weighted by contrast squared (inverse
// variance): s.pts[0..n), s.bw. Returns the side's contrast where it was measured (a trend along
// the side mixes surroundings: luma steps down onto a dark pulley and up onto a bright frame
// along one side).
double local_side_points(RefineScratch& s, const SideProfiles& sp, int Kmax, double half_window, double min_contrast,
                         double shift, const CameraIntrinsics* cam, std::size_t& n, double& slope_sum,
                         std::size_t& slope_n) {
  // The levels must lie where the side's blur has ended (inside it the position is barely
  // determined, and the plateau test drops the profile): kLevelSigmas blur sigmas out, the
  // blur measured from the profiles themselves. On a coarse grid (4:2:0 chroma: a sample
  // every 2 px) a step spreads over two samples whatever the image's blur: two samples out.
  const double sigma = side_blur_sigma(s, sp.np, Kmax, sp.h);
  const double r = std::clamp(std::max(kLevelSigmas * sigma, 2 * sp.h), half_window, kMaxLevelPx);
  locate_side_local(s, sp.np, Kmax, sp.h, r, half_window, min_contrast, shift, n, slope_sum, slope_n);
  double contrast_sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = static_cast<std::size_t>(s.prof_k2[i]);
    Point2 p{s.prof_bx[j] + sp.dir_x * s.prof_d[j], s.prof_by[j] + sp.dir_y * s.prof_d[j]};
    if (cam) p = cam->undistort(p);
    s.pts[i] = p;
    contrast_sum += std::abs(s.lev_in[j] - s.lev_out[j]);
  }
  return n > 0 ? contrast_sum / static_cast<double>(n) : 0.0;
}

// Straight-line level trends along a side (inside a + b t, outside c + d t).
struct SideTrend {
  double ia, ib, oa, ob;
};

// Edge points of a side with levels from the trends along it (the coarse pass): s.pts[0..n),
// unit weights. A profile whose own levels disagree with the trend is crossed by something and
// skipped. Returns n.
std::size_t trend_side_points(RefineScratch& s, const SideProfiles& sp, int Kmax, double R, double half_window,
                              double min_contrast, const SideTrend& tr, const CameraIntrinsics* cam,
                              double& slope_sum) {
  std::size_t n = 0;
  for (std::size_t j = 0; j < sp.np; ++j) {
    const double* e = s.prof.data() + j * static_cast<std::size_t>(Kmax);
    double d_edge = 0, slope;
    const double t = s.prof_t[j];
    const double in = tr.ia + tr.ib * t, outv = tr.oa + tr.ob * t;
    const double contrast = in - outv;
    if (!(std::abs(contrast) > min_contrast)) continue;
    // (The luma step is negative on a light background: compare with its magnitude.)
    const double tol = 0.35 * std::abs(contrast);
    if (std::abs(s.prof_in[j] - in) > tol || std::abs(s.prof_out[j] - outv) > tol) continue;
    if (!locate_edge(e, s.prof_k[j], s.prof_d0[j], sp.h, R, in, outv, half_window, d_edge, slope)) continue;
    slope_sum += slope;
    Point2 p{s.prof_bx[j] + sp.dir_x * d_edge, s.prof_by[j] + sp.dir_y * d_edge};
    if (cam) p = cam->undistort(p);
    s.bw[n] = 1.0;
    s.pts[n++] = p;
  }
  return n;
}

// After a side's robust line fit: the normal oriented outward (the TLS fit leaves its sign free),
// the kept points' RMS about the line and the line's sigma.
void finish_side_line(const RefineScratch& s, const SideGeom& g, std::size_t n, int inl, double sigma,
                      double along_grid, std::size_t k, Line& line, SquareFit& out) {
  if (line.nx * g.nx + line.ny * g.ny < 0) {
    line.nx = -line.nx;
    line.ny = -line.ny;
    line.c = -line.c;
  }
  out.inliers += inl;
  out.side_profiles[k] = inl;
  double r2 = 0;  // RMS of the kept edge points about the line
  for (std::size_t i = 0; i < n; ++i) {
    if (s.w[i] > 0) r2 += s.res[i] * s.res[i];
  }
  out.side_rms_px[k] = std::sqrt(r2 / inl);
  // Edge errors are correlated over a JPEG block (and a blur's width): the line has about one
  // independent sample per kErrorCorrelationPx of side, not one per profile. A block is 8
  // samples of the signal's own grid: 16 image px along a side of 4:2:0 chroma.
  const double independent = std::min(static_cast<double>(inl), g.L * along_grid / kErrorCorrelationPx);
  out.line_sigma_px[k] = sigma / std::sqrt(std::max(independent, 1.0));
}

// The line through side k of a quadrilateral (image px) in the ideal image, normal outward.
Line quad_side_line(const std::array<Point2, 4>& quad, std::size_t k, const CameraIntrinsics* cam) {
  Point2 a = quad[k], b = quad[(k + 1) % 4];
  if (cam) a = cam->undistort(a), b = cam->undistort(b);
  const double L = std::max(std::hypot(b.x - a.x, b.y - a.y), 1e-9);
  const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;
  return {nx, ny, nx * a.x + ny * a.y};
}

// Side k of a refinement that tolerates one unmeasured side (see refine_square) keeps the
// quadrilateral's side as its line; false if another side is unmeasured already.
bool keep_unmeasured_side(const std::array<Point2, 4>& quad, std::size_t k, const CameraIntrinsics* cam, Line& line,
                          SquareFit& out) {
  if (out.unmeasured_side >= 0 && out.unmeasured_side != static_cast<int>(k)) return false;
  out.unmeasured_side = static_cast<int>(k);
  line = quad_side_line(quad, k, cam);
  out.side_profiles[k] = 0;
  out.side_rms_px[k] = 0;
  out.contrast[k] = 0;
  out.sharpness[k] = 0;
  out.line_sigma_px[k] = 1.0;
  return true;
}

void fail_side(SquareFit& out, std::size_t k, std::size_t kept, std::size_t profiles) {
  out.failed_side = static_cast<int>(k);
  out.failed_kept = static_cast<int>(kept);
  out.failed_profiles = static_cast<int>(profiles);
}

template <class Signal>
bool one_pass(const Signal& sig, const std::array<Point2, 4>& quad, double R, double half_window, double level_reach,
              double step_along, double min_contrast, bool sides_optional, bool local_levels, double max_shift,
              const CameraIntrinsics* cam, RefineScratch& s, std::array<Line, 4>& lines, SquareFit& out,
              bool tolerate_one = false) {
  auto tolerate = [&](std::size_t k) { return tolerate_one && keep_unmeasured_side(quad, k, cam, lines[k], out); };
  // Profile storage stride: the 0.5 px normal profile is the longest kind.
  const int Kmax = static_cast<int>(std::lround(2 * R / kStepAcross)) + 1;
  const std::size_t max_profiles = std::min(s.pts.size(), s.prof.size() / static_cast<std::size_t>(Kmax));
  out.samples = 0;
  out.inliers = 0;
  double sigma_sum = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 a = quad[k], b = quad[(k + 1) % 4];
    const double L = std::hypot(b.x - a.x, b.y - a.y);
    out.side_profiles[k] = 0;
    out.side_rms_px[k] = 0;
    if (!(L > 4 * R)) {
      out.failed_side = static_cast<int>(k);
      return false;
    }
    const double ux = (b.x - a.x) / L, uy = (b.y - a.y) / L;
    const SideGeom g{a, L, ux, uy, uy, -ux};
    const double margin = R + 2;
    SideProfiles sp;
    if (std::abs(g.ny) >= kGridCos || std::abs(g.nx) >= kGridCos) {
      sample_grid_profiles(sig, g, R, margin, step_along, level_reach, Kmax, max_profiles, s, sp);
    } else {
      sample_normal_profiles(sig, g, R, margin, step_along, level_reach, Kmax, max_profiles, s, sp);
    }
    const std::size_t np = sp.np;
    out.side_sampled[k] = static_cast<int>(np);
    // A side without a usable step: fatal for the primary signal; for luma (sides_optional) the
    // side keeps its chroma line (contrast 0 gives it no weight in the merge).
    out.contrast[k] = 0;
    if (np < static_cast<std::size_t>(kMinInliers)) {
      if (sides_optional) continue;
      fail_side(out, k, 0, np);
      if (tolerate(k)) continue;
      return false;
    }
    SideTrend tr;
    fit_trend(s.prof_t, s.prof_in, np, s.tmp, tr.ia, tr.ib);
    fit_trend(s.prof_t, s.prof_out, np, s.tmp, tr.oa, tr.ob);
    const double t_mid = 0.5 * L;
    out.contrast[k] = std::abs((tr.ia + tr.ib * t_mid) - (tr.oa + tr.ob * t_mid));
    std::size_t n = 0;
    double slope_sum = 0;
    std::size_t slope_n = 0;  // profiles slope_sum is over
    if (local_levels) {
      out.contrast[k] = local_side_points(s, sp, Kmax, half_window, min_contrast, max_shift, cam, n, slope_sum, slope_n);
    } else {
      n = trend_side_points(s, sp, Kmax, R, half_window, min_contrast, tr, cam, slope_sum);
      slope_n = n;
      // The coarse pass's levels come from a trend along the side, taken far out (the corners may
      // be a few px off): where a texture or a bar runs along the whole side right beyond the edge
      // no profile agrees with the trend. Then this side too is located with local levels, letting
      // the edge lie as far from the coarse line as the profiles allow.
      if (n < static_cast<std::size_t>(kMinInliers)) {
        out.contrast[k] =
            local_side_points(s, sp, Kmax, half_window, min_contrast, R - kMaxLevelPx - 1.6, cam, n, slope_sum, slope_n);
      }
    }
    out.samples += static_cast<int>(np);
    out.sharpness[k] = n > 0 && slope_n > 0 ? slope_sum / static_cast<double>(slope_n) : 0.0;
    double sigma = 0;
    int inl = 0;
    if (!fit_line_robust(s, n, lines[k], sigma, inl)) {
      if (!sides_optional) {
        fail_side(out, k, n, np);
        if (tolerate(k)) continue;
        return false;
      }
      out.contrast[k] = 0;
      continue;
    }
    const double along_grid = std::abs(ux) >= std::abs(uy) ? sig.gsx() : sig.gsy();
    finish_side_line(s, g, n, inl, sigma, along_grid, k, lines[k], out);
    sigma_sum += sigma;
  }
  out.edge_sigma_px = sigma_sum / 4;
  return true;
}

}  // namespace

void RefineScratch::reserve(std::size_t n) {
  pts.resize(n);
  bw.resize(n);
  prof_t.resize(n);
  prof.resize(n * 48);
  prof_in.resize(n);
  prof_out.resize(n);
  prof_bx.resize(n);
  prof_by.resize(n);
  prof_d0.resize(n);
  prof_k.resize(n);
  prof_k2.resize(n);
  prof_d.resize(n);
  prof_move.resize(n);
  prof_P.resize(n * 48);
  prof_ok.resize(n);
  lev_in.resize(n);
  lev_out.resize(n);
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

namespace {

// Is a BGR image's chroma its own, pixel by pixel? The edge slopes tell (refine_merge), but
// noise blunts them: at 3-5 DN on a 36 DN luma step, luma's edges look 1.1-1.2x as steep as the
// same edges in excess red, and the luma line was weighted 8 : 1 where its errors were twice the
// excess red's (random noisy scenes, uncompressed: the pulley landmarks' lines 2x worse merged
// than excess red alone). The paper's pixel-scale texture (sensor noise, grain) tells too: in a
// camera's own pixels excess red carries more of it than luma (independent channel noise:
// variance 0.85 against 0.45 of a channel's, more with red's shot noise; a grain of the paper's
// colour (E / Y)^2 ~ 1.6), while chroma decoded from a JPEG has lost most of it (quantised,
// upsampled). The ratio of the two energies (squared second differences along rows) inside the
// square, away from every side's blur, median of 3 x 3 patches (a cable or a speck across a few
// does not decide); -1 where unknown (planes: their subsampling is known) or the paper shows no
// texture. Rounding alone can give a JPEG decode's flat paper a high ratio too, so it counts
// only where the edges are not clearly softer in chroma (kSharpNoisy; JPEG decodes: 0.55-0.78).
constexpr double kFullResNoiseRatio = 1.0;
constexpr double kSharpNoisy = 0.8;

double interior_noise_ratio(const LumaSignal&, const SquareFit&, RefineScratch&) { return -1; }

double interior_noise_ratio(const BgrLumaSignal& sig, const SquareFit& f, RefineScratch&) {
  const BgrView& v = sig.bgr;
  const double half = 0.3 * f.side_px;
  const int x0 = std::max(1, static_cast<int>(f.center_px.x - half)), x1 = std::min(v.width - 2, static_cast<int>(f.center_px.x + half));
  const int y0 = std::max(0, static_cast<int>(f.center_px.y - half)), y1 = std::min(v.height - 1, static_cast<int>(f.center_px.y + half));
  if (x1 - x0 < 6 || y1 - y0 < 6) return -1;
  std::array<double, 9> se{}, sy{}, ratio{};
  for (int y = y0; y <= y1; ++y) {
    const std::uint8_t* row = v.data + static_cast<std::ptrdiff_t>(y) * v.stride;
    const std::size_t py = static_cast<std::size_t>(3 * (y - y0) / (y1 - y0 + 1));
    for (int x = x0; x <= x1; ++x) {
      const std::uint8_t* p = row + 3 * x;
      const double de = bgr_excess_red(p - 3) - 2 * bgr_excess_red(p) + bgr_excess_red(p + 3);
      const double dy = bgr_luma(p - 3) - 2 * bgr_luma(p) + bgr_luma(p + 3);
      const std::size_t i = 3 * py + static_cast<std::size_t>(3 * (x - x0) / (x1 - x0 + 1));
      se[i] += de * de;
      sy[i] += dy * dy;
    }
  }
  const double pixels = (x1 - x0 + 1) * (y1 - y0 + 1) / 9.0;
  for (std::size_t i = 0; i < 9; ++i) {
    if (sy[i] < 0.05 * pixels) return -1;  // below 0.2 DN of texture: nothing to tell by
    ratio[i] = se[i] / sy[i];
  }
  std::nth_element(ratio.begin(), ratio.begin() + 4, ratio.end());
  return ratio[4];
}

// How far chroma counts as full resolution (0..1; see refine_merge): known coarse on subsampled
// planes; on BGR it may be a JPEG decode (chroma upsampled from half resolution: edges ~0.7 as
// steep as luma's on data/frames, 0.93 at most per landmark) or a true full-resolution image
// (0.97-1.03 on renders), compared on the sides both signals measured.
template <class Luma>
double chroma_full_resolution(const Luma& sig, const SquareFit& first, const SquareFit& second,
                              RefineScratch& scratch, bool chroma_subsampled) {
  if (chroma_subsampled) return 0;
  double sharp = 0;
  int sides = 0;  // measured on both signals (a side without luma edges tells nothing)
  for (std::size_t k = 0; k < 4; ++k) {
    if (!(first.sharpness[k] > 0 && second.sharpness[k] > 0)) continue;
    sharp += first.sharpness[k] / second.sharpness[k];
    ++sides;
  }
  sharp = sides > 0 ? sharp / sides : 0.0;
  // Noise blunts that test (see interior_noise_ratio): a BGR image whose chroma carries more
  // pixel-scale texture than its luma, with edges not clearly softer, is its own.
  if (sharp > kSharpNoisy && interior_noise_ratio(sig, first, scratch) > kFullResNoiseRatio) return 1;
  return std::clamp((sharp - kSharpCoarse) / (kSharpFull - kSharpCoarse), 0.0, 1.0);
}

// A side chroma could not measure starts from the blob's side (a few px off): luma's coarse pass
// locates it first (long profiles, levels from the trend along the side), and the fine pass
// starts from `start`, the corners with that side moved there. False if luma does not see it.
template <class Luma>
bool luma_start(const Luma& sig, const SquareFit& first, double window_px, const CameraIntrinsics* cam,
                RefineScratch& scratch, std::array<Point2, 4>& start) {
  const auto um = static_cast<std::size_t>(first.unmeasured_side);
  std::array<Line, 4> lines = first.lines;
  SquareFit coarse;
  if (!one_pass(sig, first.corners_px, window_px + 7, window_px, window_px + 6, 2.0, kMinLumaContrast, true, false,
                1.5, cam, scratch, lines, coarse) ||
      coarse.side_profiles[um] < kMinInliers) {
    return false;
  }
  std::array<Line, 4> moved = first.lines;
  moved[um] = lines[um];
  if (!finish_geometry(moved, cam, coarse)) return false;
  start = coarse.corners_px;
  return true;
}

// Luma's weight against excess red's (1) for side k (see kLumaWeight), before the step ratio's
// ramp; `disagree_px`: how far the luma line lies from the chroma line at the side's middle.
double luma_weight(const SquareFit& first, const SquareFit& second, std::size_t k, double full_res, double disagree_px) {
  const double sa = first.line_sigma_px[k], sb = second.line_sigma_px[k];
  // Inverse-variance weight of luma where the chroma line is as good as its spread says: full
  // resolution chroma. There excess red is the landmark's own signal while luma steps at
  // everything beside it (bars, shadows, texture): a luma line farther from the chroma line
  // than 3 sigma of the two is suspect, and weighted down as a Cauchy residual (random scenes,
  // uncompressed: corner RMS 0.106 -> 0.08 px). Not on coarse chroma, whose own errors are
  // correlated along the side (JPEG blocks): there the two disagree by ~0.1 px on clean frames.
  const double iv = (sa * sa) / std::max(sb * sb, 1e-12);
  const double u = disagree_px / std::max(3 * std::hypot(sa, sb), 1e-9);
  // Luma's share of its sampled profiles kept, against excess red's on the side (see
  // kLumaKeptOff), unless the excess-red line is loose itself (see kLooseChromaPx).
  const double luma_kept = second.side_profiles[k] / std::max(1.0, static_cast<double>(second.side_sampled[k]));
  const double chroma_kept = first.side_profiles[k] / std::max(1.0, static_cast<double>(first.side_sampled[k]));
  const double kept = luma_kept / std::max(0.05, chroma_kept), loose = sa / kLooseChromaPx;
  const double kept_w = std::max(std::clamp((kept - kLumaKeptOff) / (kLumaKeptFull - kLumaKeptOff), 0.0, 1.0),
                                 std::min(1.0, loose * loose));
  const double floor2 = kLumaFloorPx * kLumaFloorPx;
  const double coarse_w = std::min(kLumaWeight, (sa * sa + kLumaWeight * floor2) / (sb * sb + floor2));
  const double luma_w = (1 - full_res) * coarse_w * kept_w + full_res * std::min(kLumaWeight, iv) / (1 + u * u);
  return luma_w;
}

}  // namespace

template <class Signal>
void refine_merge(const Signal& sig, const SquareFit& first, double window_px, const CameraIntrinsics* cam,
                  RefineScratch& scratch, SquareFit& out, double step_along_px, bool chroma_subsampled) {
  out = first;
  out.luma_profiles = {0, 0, 0, 0};
  out.disagree = {false, false, false, false};
  SquareFit second;
  std::array<Line, 4> lines;
  const int um = first.unmeasured_side;
  std::array<Point2, 4> start = first.corners_px;
  if (um >= 0 && !luma_start(sig, first, window_px, cam, scratch, start)) return;
  // From the chroma lines (within a few 0.1 px): a luma edge farther off is another edge.
  if (!one_pass(sig, start, fine_reach(window_px, 1.0), window_px, window_px + 1, step_along_px,
                kMinLumaContrast, true, true, 1.0, cam, scratch, lines, second)) {
    return;
  }
  std::array<Line, 4> merged = first.lines;
  const double full_res = chroma_full_resolution(sig, first, second, scratch, chroma_subsampled);
  for (std::size_t k = 0; k < 4; ++k) {
    Line b = lines[k];
    const Line& a = first.lines[k];
    if (a.nx * b.nx + a.ny * b.ny < 0) b = {-b.nx, -b.ny, -b.c};
    // Two measurements of one line, weighted by the signals' reliability (see kLumaWeight).
    const double sa = first.line_sigma_px[k], sb = second.line_sigma_px[k];
    const double ratio = second.contrast[k] / std::max(first.contrast[k], 1e-9);
    // How far the luma line lies from the chroma line at the side's middle (on the chroma line).
    const Point2 m{0.5 * (first.corners_ideal[k].x + first.corners_ideal[(k + 1) % 4].x),
                   0.5 * (first.corners_ideal[k].y + first.corners_ideal[(k + 1) % 4].y)};
    const double disagree_px = std::abs(b.nx * m.x + b.ny * m.y - b.c) - std::abs(a.nx * m.x + a.ny * m.y - a.c);
    const double luma_w = luma_weight(first, second, k, full_res, disagree_px);
    double wa = 1.0, wb = luma_w * std::clamp((ratio - kLumaRatioOff) / (kLumaRatioFull - kLumaRatioOff), 0.0, 1.0);
    if (static_cast<int>(k) == um) {
      // The side only luma measured: its line, if luma kept enough of its profiles.
      if (second.side_profiles[k] < kMinInliers || second.contrast[k] <= 0) continue;
      wa = 0, wb = 1;
      out.unmeasured_side = -1;
      out.side_profiles[k] = second.side_profiles[k];
      out.side_rms_px[k] = second.side_rms_px[k];
    }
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
    // Sigma of the weighted mean of two independent estimates, and their disagreement at the
    // side's middle: two signals that see one edge in different places say that one of them is
    // biased (JPEG ringing, clutter next to the edge), which their spreads do not show.
    out.line_sigma_px[k] = static_cast<int>(k) == um ? sb : std::hypot(std::hypot(wa * sa, wb * sb) / (wa + wb), 0.5 * disagree_px);
  }
  for (std::size_t k = 0; k < 4; ++k) {
    // The luma line of a side whose luma step was measured, oriented as the chroma line.
    Line b = lines[k];
    const Line& a = first.lines[k];
    if (second.contrast[k] <= 0 || second.side_profiles[k] == 0 || static_cast<int>(k) == um) continue;
    if (a.nx * b.nx + a.ny * b.ny < 0) b = {-b.nx, -b.ny, -b.c};
    const Point2 m{0.5 * (first.corners_ideal[k].x + first.corners_ideal[(k + 1) % 4].x),
                   0.5 * (first.corners_ideal[k].y + first.corners_ideal[(k + 1) % 4].y)};
    const double apart = std::abs((b.nx * m.x + b.ny * m.y - b.c) - (a.nx * m.x + a.ny * m.y - a.c));
    out.disagree[k] = apart > kSideDisagreePx;
    out.chroma_lines[k] = a;
    out.luma_lines[k] = b;
  }
  out.luma_profiles = second.side_profiles;
  if (!finish_geometry(merged, cam, out)) out = first;
}

template <class Signal>
bool refine_square(const Signal& sig, const std::array<Point2, 4>& coarse, double window_px,
                   const CameraIntrinsics* cam, RefineScratch& scratch, SquareFit& out, bool fine_only,
                   double fine_step_px, bool tolerate_one_side) {
  if (scratch.pts.size() < 4096) scratch.reserve(4096);
  out.unmeasured_side = -1;
  std::array<Point2, 4> quad = coarse;
  std::array<Line, 4> lines;
  // Pass 1 from the coarse corners (a few px off) with longer profiles; pass 2 from pass 1.
  // Pass 2's profiles are centred on pass 1's lines (within ~0.1 px), so its levels are taken
  // right beyond the window.
  const double max_shift = fine_only ? 2.5 : 1.5;
  const double reach[2] = {window_px + 7, fine_reach(window_px, max_shift)};
  const double level_reach[2] = {window_px + 6, window_px + 1};
  const double steps[2] = {2.0, fine_step_px};
  for (int pass = fine_only ? 1 : 0; pass < 2; ++pass) {
    // The fine pass starts from the coarse pass's lines (within ~1 px) or, in tracking, from the
    // predicted corners (within ~2 px).
    if (!one_pass(sig, quad, reach[pass], window_px, level_reach[pass], steps[pass], kMinContrast, false,
                  pass == 1, max_shift, cam, scratch, lines, out, tolerate_one_side)) {
      return false;
    }
    if (!finish_geometry(lines, cam, out)) return false;
    quad = out.corners_px;
  }
  return true;
}

namespace {

// Coloured material beside a landmark is a second step of the excess red right beyond the
// paper's: reddish material (orange card, wood, pink paper, a reddish pulley: excess red 40-90
// against the paper's ~110) as paper -> reddish -> grey, and a green or blue board (excess red
// -35 to -45) behind a grey band (a platform's rim, a disk's or a bar's edge 1-3 px beyond the
// side) as paper -> grey -> board. Where the band ends within a few px of the edge no level
// beyond the edge is its own, and the excess-red line lands between the two steps (a platform
// rim 2 mm wide on a green board: all four sides of the effector 0.45 px out at JPEG q85, luma
// not measurable there). Grey has no chroma, so the chroma signal normal to the material's
// (Cr, Cb) is zero on the material and on grey alike: there the paper's edge is the only step.
// A sample beyond a side is coloured when its chroma lies off the line from grey to the paper's
// by more than kReddishOffE (excess-red units; pink paper ~17, wood 20-30, orange card ~50 in
// full light, green board ~40): a blur of the paper's edge into grey stays on that line,
// whatever its mix, and so does JPEG's ringing of the paper's step, to a few units. Each side
// has its own material's colour (a strip beside one, the board beside another): a side takes
// its line from the signal nulling its own colour.
constexpr double kReddishOffE = 10.0;
constexpr double kReddishMinE = 15.0;        // ... and |excess red| (not purple, not a pale tint)
constexpr int kReddishSamples = 3;           // of kOutsideSamples x 4 per side, to call it coloured
constexpr int kOutsideSamples = 12;          // along a side, at each distance beyond it
constexpr double kOutsidePx[4] = {1.5, 2.5, 4.0, 6.0};
constexpr double kSameColourCos = 0.97;
// A square with a side measured on another signal than excess red: its paper must reach this
// far inside every side at this share of its level at the centre (a side on a reddish strip's
// far edge has the strip inside it: pink ~0.65 of the paper).
constexpr double kPaperInsidePx = 3.0, kPaperInsideShare = 0.8;  // two sides' materials of one colour (within 14 degrees)


// Per side, the coloured material's chroma (E, 1.402 (Cb - 128)) beyond it (the mean of that
// side's samples farthest off the paper's line: least mixed with the paper or grey) and how many
// coloured samples it has; false if no side has any.
template <class Signal>
bool outside_colours(const Signal& sig, const SquareFit& fit, std::array<std::array<double, 2>, 4>& colour,
                     std::array<int, 4>& count) {
  const auto er = mix_signal(sig, 1, 0), eb = mix_signal(sig, 0, 1);
  const Point2 c = fit.center_px;
  double pr = 0, pb = 0;
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      double vr, vb;
      if (!er.sample(c.x + 3 * i, c.y + 3 * j, vr) || !eb.sample(c.x + 3 * i, c.y + 3 * j, vb)) return false;
      pr += vr / 9, pb += vb / 9;
    }
  }
  const double paper_level = std::hypot(pr, pb);
  if (!(paper_level > kMinContrast)) return false;
  const double ur = pr / paper_level, ub = pb / paper_level;
  bool any = false;
  for (std::size_t k = 0; k < 4; ++k) {
    std::array<double, kOutsideSamples * 4 * 3> smp;  // (E, Cb, off-line) of the coloured samples
    std::size_t n = 0;
    double off_max = 0;
    const Point2 a = fit.corners_px[k], b = fit.corners_px[(k + 1) % 4];
    const double L = std::hypot(b.x - a.x, b.y - a.y);
    const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;  // outward
    count[k] = 0;
    for (int i = 0; i < kOutsideSamples; ++i) {
      const double t = 0.1 + 0.8 * (i + 0.5) / kOutsideSamples;
      for (const double d : kOutsidePx) {
        const double x = a.x + (b.x - a.x) * t + nx * d, y = a.y + (b.y - a.y) * t + ny * d;
        double vr, vb;
        if (!er.sample(x, y, vr) || !eb.sample(x, y, vb)) continue;
        const double off = std::abs(ur * vb - ub * vr);
        if (std::abs(vr) < kReddishMinE || off < kReddishOffE) continue;
        smp[n] = vr, smp[n + 1] = vb, smp[n + 2] = off;
        n += 3;
        off_max = std::max(off_max, off);
        ++count[k];
      }
    }
    colour[k] = {0, 0};
    if (n == 0) continue;
    any = true;
    double m = 0;
    for (std::size_t i = 0; i < n; i += 3) {
      if (smp[i + 2] < 0.7 * off_max) continue;
      colour[k][0] += smp[i], colour[k][1] += smp[i + 1], m += 1;
    }
    colour[k][0] /= m, colour[k][1] /= m;
  }
  return any;
}

}  // namespace

template <class Signal>
void relocate_reddish_sides(const Signal& sig, double window_px, const CameraIntrinsics* cam, RefineScratch& scratch,
                            SquareFit& fit, double step_px) {
  if (!has_mix(sig)) return;
  std::array<std::array<double, 2>, 4> colour{};
  std::array<int, 4> count{};
  if (!outside_colours(sig, fit, colour, count)) return;
  const auto er = mix_signal(sig, 1, 0), eb = mix_signal(sig, 0, 1);
  const double pr = er.at(fit.center_px.x, fit.center_px.y), pb = eb.at(fit.center_px.x, fit.center_px.y);
  std::array<Line, 4> lines = fit.lines;
  SquareFit out = fit;
  std::array<bool, 4> done{};
  bool moved = false;
  // One refit per colour: each side beyond which that colour lies (within kSameColourCos) takes
  // its line from the signal that nulls it.
  for (std::size_t k = 0; k < 4; ++k) {
    if (done[k] || count[k] < kReddishSamples) continue;
    // The chroma direction normal to this colour's, signed so that the paper is positive.
    const double norm = std::hypot(colour[k][0], colour[k][1]);
    double a = -colour[k][1] / norm, b = colour[k][0] / norm;
    double paper_level = a * pr + b * pb;
    if (paper_level < 0) a = -a, b = -b, paper_level = -paper_level;
    // Paper and material of about one hue (a red distractor beside it): nothing to null.
    if (paper_level < kMinContrast + 5) continue;
    SquareFit g;
    if (!refine_square(mix_signal(sig, a, b), fit.corners_px, window_px, cam, scratch, g, false, step_px)) continue;
    for (std::size_t j = k; j < 4; ++j) {
      if (done[j] || count[j] < kReddishSamples) continue;
      const double cj = (colour[j][0] * colour[k][0] + colour[j][1] * colour[k][1]) / (std::hypot(colour[j][0], colour[j][1]) * norm);
      if (cj < kSameColourCos) continue;
      done[j] = true;
      lines[j] = g.lines[j];
      if (out.unmeasured_side == static_cast<int>(j)) out.unmeasured_side = -1;  // measured here
      out.line_sigma_px[j] = g.line_sigma_px[j];
      out.side_profiles[j] = g.side_profiles[j];
      out.side_sampled[j] = g.side_sampled[j];
      out.side_rms_px[j] = g.side_rms_px[j];
      moved = true;
    }
  }
  if (moved && finish_geometry(lines, cam, out)) fit = out;
}

// The paper's level just inside each side, against its level at the centre (see the header).
template <class Signal>
bool paper_inside_sides(const Signal& sig, const SquareFit& fit) {
  double centre[9];
  std::size_t m = 0;
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      double v;
      if (sig.sample(fit.center_px.x + 4 * i, fit.center_px.y + 4 * j, v)) centre[m++] = v;
    }
  }
  if (m < 5) return false;
  std::nth_element(centre, centre + m / 2, centre + m);
  const double paper = centre[m / 2];
  if (!(paper > kMinContrast)) return false;
  constexpr int kAlong = 15;
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 a = fit.corners_px[k], b = fit.corners_px[(k + 1) % 4];
    const double L = std::hypot(b.x - a.x, b.y - a.y);
    const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;  // outward
    double v[kAlong];
    std::size_t n = 0;
    for (int i = 0; i < kAlong; ++i) {
      const double t = 0.1 + 0.8 * (i + 0.5) / kAlong;
      const double x = a.x + (b.x - a.x) * t - nx * kPaperInsidePx, y = a.y + (b.y - a.y) * t - ny * kPaperInsidePx;
      if (sig.sample(x, y, v[n])) ++n;
    }
    if (n < kAlong / 2) return false;
    std::nth_element(v, v + n / 2, v + n);
    if (v[n / 2] < kPaperInsideShare * paper) return false;
  }
  return true;
}

template bool paper_inside_sides<CrSignal>(const CrSignal&, const SquareFit&);
template bool paper_inside_sides<BgrSignal>(const BgrSignal&, const SquareFit&);
template void relocate_reddish_sides<CrSignal>(const CrSignal&, double, const CameraIntrinsics*, RefineScratch&,
                                               SquareFit&, double);
template void relocate_reddish_sides<BgrSignal>(const BgrSignal&, double, const CameraIntrinsics*, RefineScratch&,
                                                SquareFit&, double);
template bool refine_square<CrSignal>(const CrSignal&, const std::array<Point2, 4>&, double,
                                      const CameraIntrinsics*, RefineScratch&, SquareFit&, bool, double, bool);
template void refine_merge<LumaSignal>(const LumaSignal&, const SquareFit&, double, const CameraIntrinsics*,
                                       RefineScratch&, SquareFit&, double, bool);
template void refine_merge<BgrLumaSignal>(const BgrLumaSignal&, const SquareFit&, double, const CameraIntrinsics*,
                                          RefineScratch&, SquareFit&, double, bool);
template bool refine_square<BgrSignal>(const BgrSignal&, const std::array<Point2, 4>&, double,
                                       const CameraIntrinsics*, RefineScratch&, SquareFit&, bool, double, bool);

}  // namespace cdpr::vision::detail
