// Trace extraction per image column. The Gaussian fit uses only the unsaturated pixels of a
// small window, so a clipped or speckled peak still gives the line's centre; the COG is kept
// as the paper's baseline and the fit's starting point.
#include "cdpr/scan/trace.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace cdpr::scan {

namespace {

struct Column {
  std::array<double, 1024> v{};
  int n = 0;
};

double median_of(const Column& c) {
  std::array<double, 1024> tmp = c.v;
  auto mid = tmp.begin() + c.n / 2;
  std::nth_element(tmp.begin(), mid, tmp.begin() + c.n);
  return *mid;
}

// The peak row: the middle of the run of maximal values (a saturated plateau's centre).
int peak_row(const Column& c) {
  int best = 0;
  for (int y = 1; y < c.n; ++y) {
    if (c.v[static_cast<std::size_t>(y)] > c.v[static_cast<std::size_t>(best)]) best = y;
  }
  int end = best;
  while (end + 1 < c.n && c.v[static_cast<std::size_t>(end + 1)] == c.v[static_cast<std::size_t>(best)]) ++end;
  return (best + end) / 2;
}

// COG over the connected pixels above background + fraction of the peak height.
bool cog(const Column& c, int peak, double bg, double fraction, TracePoint& p) {
  const double top = c.v[static_cast<std::size_t>(peak)] - bg;
  const double thr = bg + fraction * top;
  int a = peak, b = peak;
  while (a > 0 && c.v[static_cast<std::size_t>(a - 1)] > thr) --a;
  while (b + 1 < c.n && c.v[static_cast<std::size_t>(b + 1)] > thr) ++b;
  double s = 0, sy = 0, syy = 0;
  for (int y = a; y <= b; ++y) {
    const double w = c.v[static_cast<std::size_t>(y)] - bg;
    s += w;
    sy += w * y;
    syy += w * y * y;
  }
  if (s <= 0) return false;
  p.y = sy / s;
  p.sigma_px = std::sqrt(std::max(1e-6, syy / s - p.y * p.y));
  p.peak_dn = top;
  return true;
}

// Gauss-Newton (Levenberg-damped) fit of b + A exp(-(y - m)^2 / 2 s^2) to the window's
// unsaturated pixels, started from the COG.
bool gauss(const Column& c, int peak, double bg, const TraceOptions& o, TracePoint& p) {
  Eigen::Vector4d q(p.peak_dn, p.y, std::clamp(p.sigma_px, 0.5, 4.0), bg);  // A m s b
  const int a = std::max(0, peak - o.window_px), b = std::min(c.n - 1, peak + o.window_px);
  double lambda = 1e-3;
  auto cost = [&](const Eigen::Vector4d& x) {
    double e = 0;
    for (int y = a; y <= b; ++y) {
      const double v = c.v[static_cast<std::size_t>(y)];
      if (v >= o.saturation_dn) continue;
      const double u = (y - x[1]) / x[2];
      const double r = x[3] + x[0] * std::exp(-0.5 * u * u) - v;
      e += r * r;
    }
    return e;
  };
  double e0 = cost(q);
  int used = 0;
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix4d jtj = Eigen::Matrix4d::Zero();
    Eigen::Vector4d jtr = Eigen::Vector4d::Zero();
    used = 0;
    for (int y = a; y <= b; ++y) {
      const double v = c.v[static_cast<std::size_t>(y)];
      if (v >= o.saturation_dn) continue;
      const double u = (y - q[1]) / q[2], g = std::exp(-0.5 * u * u);
      const Eigen::Vector4d j(g, q[0] * g * u / q[2], q[0] * g * u * u / q[2], 1.0);
      jtj += j * j.transpose();
      jtr += j * (q[3] + q[0] * g - v);
      ++used;
    }
    if (used < 5) return false;
    Eigen::Matrix4d m = jtj;
    m.diagonal() *= 1.0 + lambda;
    const Eigen::Vector4d step = m.ldlt().solve(-jtr);
    const Eigen::Vector4d next = q + step;
    const double e1 = next[2] > 0.2 ? cost(next) : e0 + 1;
    if (e1 < e0) {
      q = next;
      lambda *= 0.3;
      if (e0 - e1 < 1e-12 * (1 + e0)) break;
      e0 = e1;
    } else {
      lambda *= 10;
      if (lambda > 1e6) break;
    }
  }
  if (!q.allFinite() || q[0] <= 0 || q[1] < a || q[1] > b || q[2] > 2.0 * o.window_px) return false;
  p.peak_dn = q[0];
  p.y = q[1];
  p.sigma_px = q[2];
  return true;
}

// Image slope from the neighbours two columns away, and the confidence terms.
void score(Trace& t, const TraceOptions& o) {
  auto& pts = t.points;
  std::size_t run_start = 0;
  for (std::size_t i = 0; i <= pts.size(); ++i) {
    if (i < pts.size() && (i == run_start || pts[i].x - pts[i - 1].x <= 1.5)) continue;
    const std::size_t n = i - run_start;
    for (std::size_t k = run_start; k < i; ++k) {
      const std::size_t lo = k >= run_start + 2 ? k - 2 : run_start, hi = std::min(i - 1, k + 2);
      TracePoint& p = pts[k];
      p.slope_deg = hi > lo ? std::atan(std::abs((pts[hi].y - pts[lo].y) / (pts[hi].x - pts[lo].x))) * 180.0 /
                                  std::numbers::pi
                            : 90.0;
      const double pos = static_cast<double>(std::min(k - run_start, i - 1 - k)) / std::max(1.0, static_cast<double>(n - 1));
      const double c_end = o.end_fraction > 0 ? std::clamp(pos / o.end_fraction, 0.0, 1.0) : 1.0;
      const double c_int = std::clamp(p.peak_dn / (3.0 * o.min_peak_dn), 0.0, 1.0);
      const double c_slope = std::clamp(1.0 - p.slope_deg / o.max_slope_deg, 0.0, 1.0);
      const double w_ok = 1.5 * o.expected_sigma_px / std::max(0.1, std::cos(p.slope_deg * std::numbers::pi / 180));
      const double c_width = std::clamp(2.0 - p.sigma_px / w_ok, 0.0, 1.0);
      p.confidence = c_int * c_slope * c_width * std::sqrt(c_end);
      p.kept = p.confidence >= o.min_confidence;
    }
    run_start = i;
  }
}

}  // namespace

std::size_t Trace::kept() const {
  return static_cast<std::size_t>(std::count_if(points.begin(), points.end(), [](const TracePoint& p) { return p.kept; }));
}

Trace extract_trace(const PlaneView& img, const TraceOptions& o) {
  Trace t;
  if (img.empty() || img.height > 1024) return t;
  Column c;
  c.n = img.height;
  for (int x = 0; x < img.width; ++x) {
    for (int y = 0; y < img.height; ++y) c.v[static_cast<std::size_t>(y)] = img.row(y)[x];
    const double bg = median_of(c);
    const int peak = peak_row(c);
    if (c.v[static_cast<std::size_t>(peak)] - bg < o.min_peak_dn) continue;
    TracePoint p;
    p.x = x;
    if (!cog(c, peak, bg, o.cog_fraction, p)) continue;
    if (o.method == TraceMethod::gauss && !gauss(c, peak, bg, o, p)) continue;
    t.points.push_back(p);
  }
  score(t, o);
  return t;
}

}  // namespace cdpr::scan
