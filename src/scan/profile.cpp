#include "cdpr/scan/profile.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <unordered_map>

#include <Eigen/Geometry>

namespace cdpr::scan {

namespace {

using V2 = Eigen::Vector2d;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

struct Pooled {
  V2 p;
  double w;
};

// Weighted centroids of the points per grid cell: one point per cell of the outline, the views'
// overlaps already averaged, so the chain below sees a thin, even curve.
std::vector<V2> cell_centroids(const std::vector<Pooled>& pool, double cell) {
  std::unordered_map<long long, std::pair<V2, double>> cells;
  for (const auto& q : pool) {
    const long long ix = static_cast<long long>(std::floor(q.p.x() / cell));
    const long long iy = static_cast<long long>(std::floor(q.p.y() / cell));
    auto [it, fresh] = cells.try_emplace((ix << 32) ^ (iy & 0xffffffffLL), V2::Zero(), 0.0);  // Eigen leaves V2() unset
    auto& c = it->second;
    c.first += q.w * q.p;
    c.second += q.w;
  }
  std::vector<V2> out;
  out.reserve(cells.size());
  for (const auto& [k, c] : cells) {
    if (c.second > 0) out.push_back(c.first / c.second);
  }
  std::sort(out.begin(), out.end(), [](const V2& a, const V2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  return out;
}

// The next point of the walk: the nearest unvisited one ahead (within `reach`), or -1.
int next_ahead(const std::vector<V2>& c, const std::vector<char>& used, const V2& cur, const V2& dir, double reach) {
  int best = -1;
  double bd = reach;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (used[i]) continue;
    const V2 v = c[i] - cur;
    const double d = v.norm();
    if (d >= bd) continue;
    if (dir.squaredNorm() > 0 && v.dot(dir) < -0.3 * d) continue;  // no turning back
    bd = d;
    best = static_cast<int>(i);
  }
  return best;
}

// A gap in the outline: points left beside the walk are dropped, then the walk jumps to the
// nearest point still unvisited.
int jump_gap(const std::vector<V2>& c, std::vector<char>& used, const std::vector<V2>& chain, double near) {
  int best = -1;
  double bd = 1e300;
  const V2 cur = chain.back();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (used[i]) continue;
    bool beside = false;
    for (std::size_t k = 0; k + 2 < chain.size() && !beside; ++k) beside = (chain[k] - c[i]).norm() < near;
    if (beside) {
      used[i] = 1;
      continue;
    }
    const double d = (c[i] - cur).norm();
    if (d < bd) {
      bd = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

// A first outline through the pooled points: cell centroids walked nearest-ahead, counter-clockwise.
Result<std::vector<V2>> reference_outline(const std::vector<Pooled>& pool, double cell) {
  const std::vector<V2> c = cell_centroids(pool, cell);
  std::vector<char> used(c.size(), 0);
  std::vector<V2> chain;
  int cur = 0;  // the leftmost point
  V2 dir = V2::Zero();
  while (cur >= 0) {
    used[static_cast<std::size_t>(cur)] = 1;
    const V2 p = c[static_cast<std::size_t>(cur)];
    if (!chain.empty()) dir = (p - chain.back()).normalized();
    chain.push_back(p);
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!used[i] && (c[i] - p).norm() < 0.6 * cell) used[i] = 1;  // the same stretch of outline
    }
    cur = next_ahead(c, used, p, dir, 4.0 * cell);
    if (cur < 0) cur = jump_gap(c, used, chain, 2.0 * cell);
  }
  if (chain.size() < 20) return fail("too few points for a closed profile (" + std::to_string(chain.size()) + " cells)");
  if (polygon_area(chain) < 0) std::reverse(chain.begin(), chain.end());
  return chain;
}

// Buckets of a closed polyline's edges on a grid, for the nearest-edge queries of many points.
class EdgeGrid {
 public:
  EdgeGrid(const std::vector<V2>& p, double cell) : p_(p), cell_(cell) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      const V2 a = p[i], b = p[(i + 1) % p.size()];
      const V2 lo = a.cwiseMin(b), hi = a.cwiseMax(b);
      for (long long x = key(lo.x()); x <= key(hi.x()); ++x) {
        for (long long y = key(lo.y()); y <= key(hi.y()); ++y) grid_[pack(x, y)].push_back(i);
      }
    }
  }
  // Nearest edge within one cell around q: edge index, fraction along it, distance (or -1).
  int nearest(const V2& q, double& u, double& dist) const {
    int best = -1;
    dist = 1e300;
    const long long qx = key(q.x()), qy = key(q.y());
    for (long long x = qx - 1; x <= qx + 1; ++x) {
      for (long long y = qy - 1; y <= qy + 1; ++y) {
        const auto it = grid_.find(pack(x, y));
        if (it == grid_.end()) continue;
        for (std::size_t i : it->second) {
          const V2 a = p_[i], e = p_[(i + 1) % p_.size()] - a;
          const double l2 = e.squaredNorm();
          const double t = l2 > 0 ? std::clamp((q - a).dot(e) / l2, 0.0, 1.0) : 0.0;
          const double d = (a + t * e - q).norm();
          if (d < dist) {
            dist = d;
            u = t;
            best = static_cast<int>(i);
          }
        }
      }
    }
    return best;
  }

 private:
  long long key(double v) const { return static_cast<long long>(std::floor(v / cell_)); }
  static long long pack(long long x, long long y) { return (x << 32) ^ (y & 0xffffffffLL); }
  const std::vector<V2>& p_;
  double cell_;
  std::unordered_map<long long, std::vector<std::size_t>> grid_;
};

// The pooled points projected onto the reference outline and averaged, weighted by confidence,
// per `bin` of its length: where views overlap, the more confident points count more.
void merge_along(const std::vector<V2>& ref, const std::vector<Pooled>& pool, const ProfileOptions& o,
                 SectionProfile& out) {
  std::vector<double> s(ref.size() + 1, 0.0);
  for (std::size_t i = 0; i < ref.size(); ++i) s[i + 1] = s[i] + (ref[(i + 1) % ref.size()] - ref[i]).norm();
  const double length = s.back();
  const std::size_t nb = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(length / o.bin_mm)));
  std::vector<V2> sum(nb, V2::Zero());
  std::vector<double> wsum(nb, 0.0);
  const EdgeGrid grid(ref, std::max(1.0, o.outlier_mm));
  out.outliers = 0;
  for (const auto& q : pool) {
    double u = 0, d = 0;
    const int e = grid.nearest(q.p, u, d);
    if (e < 0 || d > o.outlier_mm) {
      ++out.outliers;
      continue;
    }
    const double at = s[static_cast<std::size_t>(e)] + u * (s[static_cast<std::size_t>(e) + 1] - s[static_cast<std::size_t>(e)]);
    const std::size_t b = std::min(nb - 1, static_cast<std::size_t>(at / length * static_cast<double>(nb)));
    sum[b] += q.w * q.p;
    wsum[b] += q.w;
  }
  out.merged.clear();
  out.merged_weight.clear();
  for (std::size_t b = 0; b < nb; ++b) {
    if (wsum[b] <= 0) continue;
    out.merged.push_back(sum[b] / wsum[b]);
    out.merged_weight.push_back(wsum[b]);
  }
}

// The noise of an ordered curve's points: each point's distance from the chord of its
// neighbours, robustly (the median ignores the corners), scaled to one point's sigma.
double curve_noise(const std::vector<V2>& p) {
  std::vector<double> d;
  const std::size_t n = p.size();
  for (std::size_t i = 0; i < n; ++i) {
    const V2 a = p[(i + n - 1) % n], b = p[i], c = p[(i + 1) % n];
    const V2 e = c - a;
    const double l = e.norm();
    if (l > 0) d.push_back(std::abs(e.x() * (b - a).y() - e.y() * (b - a).x()) / l);
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return 1.4826 * d[d.size() / 2] / std::sqrt(1.5);
}

}  // namespace

std::vector<Eigen::Vector2d> to_object_frame(const std::vector<Eigen::Vector2d>& plane_mm, const Eigen::Vector2d& axis_mm,
                                             double angle_deg) {
  const Eigen::Rotation2Dd r(-angle_deg * std::numbers::pi / 180.0);
  std::vector<V2> out;
  out.reserve(plane_mm.size());
  for (const V2& p : plane_mm) out.push_back(r * (p - axis_mm));
  return out;
}

Eigen::Vector2d EllipticFourier::at(double t) const {
  V2 p(a0, c0);
  for (std::size_t n = 0; n < a.size(); ++n) {
    const double ph = kTwoPi * static_cast<double>(n + 1) * t;
    p += V2(a[n] * std::cos(ph) + b[n] * std::sin(ph), c[n] * std::cos(ph) + d[n] * std::sin(ph));
  }
  return p;
}

std::vector<Eigen::Vector2d> EllipticFourier::sample(int count) const {
  std::vector<V2> out(static_cast<std::size_t>(std::max(0, count)), V2(a0, c0));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double ph = kTwoPi * static_cast<double>(i) / count;
    const double c1 = std::cos(ph), s1 = std::sin(ph);
    double cn = c1, sn = s1;
    for (std::size_t n = 0; n < a.size(); ++n) {  // cos, sin of n ph by rotation
      out[i] += V2(a[n] * cn + b[n] * sn, c[n] * cn + d[n] * sn);
      const double t = cn * c1 - sn * s1;
      sn = sn * c1 + cn * s1;
      cn = t;
    }
  }
  return out;
}

namespace {

// Kuhl and Giardina's descriptors of a closed polygon, one harmonic at a time; `each` is called
// after harmonic n is added with the curve's value at every vertex so far (for the selection).
template <class Each>
EllipticFourier efd_incremental(const std::vector<V2>& pts, int harmonics, std::vector<double>* t_out, Each&& each) {
  const std::size_t k = pts.size();
  EllipticFourier f;
  std::vector<double> t(k + 1, 0.0);
  for (std::size_t i = 0; i < k; ++i) t[i + 1] = t[i] + (pts[(i + 1) % k] - pts[i]).norm();
  const double len = t.back();
  if (k < 3 || !(len > 0)) return f;
  for (std::size_t i = 0; i < k; ++i) {  // the DC term: the arc-length mean
    const double dt = t[i + 1] - t[i];
    f.a0 += 0.5 * dt * (pts[i].x() + pts[(i + 1) % k].x()) / len;
    f.c0 += 0.5 * dt * (pts[i].y() + pts[(i + 1) % k].y()) / len;
  }
  std::vector<double> c1(k + 1), s1(k + 1), cn(k + 1), sn(k + 1);
  for (std::size_t i = 0; i <= k; ++i) {
    const double ph = kTwoPi * t[i] / len;
    c1[i] = cn[i] = std::cos(ph);
    s1[i] = sn[i] = std::sin(ph);
  }
  std::vector<V2> fit(k, V2(f.a0, f.c0));
  for (int n = 1; n <= harmonics; ++n) {
    const double scale = len / (2.0 * n * n * std::numbers::pi * std::numbers::pi);
    double an = 0, bn = 0, cc = 0, dn = 0;
    for (std::size_t i = 0; i < k; ++i) {
      const double dt = t[i + 1] - t[i];
      if (dt <= 0) continue;
      const V2 dp = (pts[(i + 1) % k] - pts[i]) / dt;
      const double dc = cn[i + 1] - cn[i], ds = sn[i + 1] - sn[i];
      an += dp.x() * dc;
      bn += dp.x() * ds;
      cc += dp.y() * dc;
      dn += dp.y() * ds;
    }
    f.a.push_back(scale * an);
    f.b.push_back(scale * bn);
    f.c.push_back(scale * cc);
    f.d.push_back(scale * dn);
    for (std::size_t i = 0; i < k; ++i) fit[i] += V2(f.a.back() * cn[i] + f.b.back() * sn[i], f.c.back() * cn[i] + f.d.back() * sn[i]);
    for (std::size_t i = 0; i <= k; ++i) {
      const double c = cn[i] * c1[i] - sn[i] * s1[i];
      sn[i] = sn[i] * c1[i] + cn[i] * s1[i];
      cn[i] = c;
    }
    if (!each(n, fit)) break;
  }
  if (t_out) {
    t_out->resize(k);
    for (std::size_t i = 0; i < k; ++i) (*t_out)[i] = t[i] / len;
  }
  return f;
}

// The fewest harmonics whose residual is down to the data's noise with no point beyond the
// corner tolerance (or the noise's 4 sigma, when that is larger): the filter removes the noise
// and keeps every feature the data shows.
void filter(SectionProfile& s, const ProfileOptions& o) {
  s.noise_mm = curve_noise(s.merged);
  const int max_n = std::max(1, std::min(o.max_harmonics, static_cast<int>(s.merged.size() / 2) - 1));
  const double max_allowed = std::max(o.corner_tolerance_mm, 4.0 * s.noise_mm);
  s.efd = efd_incremental(s.merged, max_n, nullptr, [&](int, const std::vector<V2>& fit) {
    double sq = 0, mx = 0;
    for (std::size_t i = 0; i < fit.size(); ++i) {
      const double d = (fit[i] - s.merged[i]).norm();
      sq += d * d;
      mx = std::max(mx, d);
    }
    s.residual_rms_mm = std::sqrt(sq / static_cast<double>(fit.size()));
    s.residual_max_mm = mx;
    return !(s.residual_rms_mm <= o.noise_factor * s.noise_mm && mx <= max_allowed);
  });
  double len = 0;
  for (std::size_t i = 0; i < s.merged.size(); ++i) len += (s.merged[(i + 1) % s.merged.size()] - s.merged[i]).norm();
  s.profile = s.efd.sample(std::max(16, static_cast<int>(std::ceil(len / o.sample_mm))));
}

}  // namespace

EllipticFourier fit_elliptic_fourier(const std::vector<Eigen::Vector2d>& pts, int harmonics, std::vector<double>* t_out) {
  return efd_incremental(pts, harmonics, t_out, [](int, const std::vector<V2>&) { return true; });
}

Result<SectionProfile> build_profile(const std::vector<ViewPoints>& views, const ProfileOptions& o) {
  std::vector<Pooled> pool;
  for (const auto& v : views) {
    for (std::size_t i = 0; i < v.points_mm.size(); ++i) {
      pool.push_back({v.points_mm[i], i < v.confidence.size() ? v.confidence[i] : 1.0});
    }
  }
  if (pool.size() < 50) return fail("too few points for a closed profile (" + std::to_string(pool.size()) + ")");
  auto ref = reference_outline(pool, o.reference_cell_mm);
  if (!ref) return std::unexpected(ref.error());
  SectionProfile s;
  s.raw_points = pool.size();
  // Twice: the second pass merges along the first pass's filtered outline, which keeps the
  // corners the coarse first outline cut.
  std::vector<V2> reference = *ref;
  for (int pass = 0; pass < 2; ++pass) {
    merge_along(reference, pool, o, s);
    if (s.merged.size() < 20) return fail("too few merged points for a closed profile");
    filter(s, o);
    reference = s.profile;
  }
  s.area_mm2 = polygon_area(s.profile);
  s.centroid_mm = polygon_centroid(s.profile);
  return s;
}

double polygon_area(const std::vector<Eigen::Vector2d>& p) {
  double a = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const V2& u = p[i];
    const V2& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

Eigen::Vector2d polygon_centroid(const std::vector<Eigen::Vector2d>& p) {
  double a = 0;
  V2 c = V2::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const V2& u = p[i];
    const V2& v = p[(i + 1) % p.size()];
    const double x = u.x() * v.y() - v.x() * u.y();
    a += x;
    c += x * (u + v);
  }
  return std::abs(a) > 0 ? V2(c / (3.0 * a)) : V2::Zero();
}

double distance_to_polygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& p) {
  double best = 1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const V2 a = p[i], e = p[(i + 1) % p.size()] - a;
    const double l2 = e.squaredNorm();
    const double t = l2 > 0 ? std::clamp((q - a).dot(e) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * e - q).norm());
  }
  return best;
}

}  // namespace cdpr::scan
