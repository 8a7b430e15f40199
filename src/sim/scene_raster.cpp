#include "cdpr/sim/scene_raster.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::sim {

namespace {

// One Sutherland-Hodgman pass against the half-plane sign * (p[axis] - bound) <= 0. Exact for
// area: the clip window is convex, and the degenerate edges it can leave along the window
// border add zero area.
void clip_half_plane(const std::vector<Eigen::Vector2d>& in, std::vector<Eigen::Vector2d>& out, int axis,
                     double bound, double sign) {
  out.clear();
  const std::size_t n = in.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = in[i];
    const Eigen::Vector2d& b = in[(i + 1) % n];
    const double da = sign * (a[axis] - bound);
    const double db = sign * (b[axis] - bound);
    if (da <= 0) out.push_back(a);
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) {
      const double t = da / (da - db);
      Eigen::Vector2d p = a + t * (b - a);
      p[axis] = bound;  // exactly on the border, whatever the rounding of t
      out.push_back(p);
    }
  }
}

}  // namespace

void CoverageRaster::rasterize(std::span<const Eigen::Vector2d> polygon_px, int width, int height) {
  cols_ = rows_ = 0;
  x0_ = y0_ = 0;
  if (polygon_px.size() < 3 || width <= 0 || height <= 0) return;
  clipped_.assign(polygon_px.begin(), polygon_px.end());
  for (const auto& p : clipped_) {
    if (!p.allFinite()) return;
  }
  // The image area in pixel-edge coordinates.
  const double lo_x = -0.5, hi_x = width - 0.5, lo_y = -0.5, hi_y = height - 0.5;
  clip_half_plane(clipped_, scratch_, 0, lo_x, -1.0);
  clip_half_plane(scratch_, clipped_, 0, hi_x, 1.0);
  clip_half_plane(clipped_, scratch_, 1, lo_y, -1.0);
  clip_half_plane(scratch_, clipped_, 1, hi_y, 1.0);
  if (clipped_.size() < 3) return;

  double min_x = clipped_[0].x(), max_x = min_x, min_y = clipped_[0].y(), max_y = min_y;
  for (const auto& p : clipped_) {
    min_x = std::min(min_x, p.x());
    max_x = std::max(max_x, p.x());
    min_y = std::min(min_y, p.y());
    max_y = std::max(max_y, p.y());
  }
  x0_ = std::clamp(static_cast<int>(std::floor(min_x + 0.5)), 0, width - 1);
  y0_ = std::clamp(static_cast<int>(std::floor(min_y + 0.5)), 0, height - 1);
  const int x1 = std::clamp(static_cast<int>(std::floor(max_x + 0.5)), 0, width - 1);
  const int y1 = std::clamp(static_cast<int>(std::floor(max_y + 0.5)), 0, height - 1);
  cols_ = x1 - x0_ + 1;
  rows_ = y1 - y0_ + 1;
  acc_cols_ = cols_ + 2;
  accum_.assign(static_cast<std::size_t>(acc_cols_) * static_cast<std::size_t>(rows_), 0.0);

  // Cell coordinates: cell c spans [c, c + 1], i.e. pixel x0 + c spans [x0 + c - 0.5, x0 + c + 0.5].
  const double ox = x0_ - 0.5, oy = y0_ - 0.5;
  auto cell = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(std::clamp(p.x() - ox, 0.0, static_cast<double>(cols_)),
                           std::clamp(p.y() - oy, 0.0, static_cast<double>(rows_)));
  };
  const std::size_t n = clipped_.size();
  for (std::size_t i = 0; i < n; ++i) add_edge(cell(clipped_[i]), cell(clipped_[(i + 1) % n]));

  coverage_.resize(static_cast<std::size_t>(cols_) * static_cast<std::size_t>(rows_));
  for (int r = 0; r < rows_; ++r) {
    const double* a = accum_.data() + static_cast<std::ptrdiff_t>(r) * acc_cols_;
    double* out = coverage_.data() + static_cast<std::ptrdiff_t>(r) * cols_;
    double acc = 0.0;
    for (int c = 0; c < cols_; ++c) {
      acc += a[c];
      out[c] = std::min(std::abs(acc), 1.0);
    }
  }
}

// Signed area accumulation of one edge (R. Levien's font-rs): each row the edge crosses adds,
// to the cells it passes, the exact trapezoid areas to its right; a prefix sum along the row
// then gives the area of the polygon inside every cell.
void CoverageRaster::add_edge(Eigen::Vector2d p0, Eigen::Vector2d p1) {
  if (p0.y() == p1.y()) return;
  double dir = 1.0;
  if (p0.y() > p1.y()) {
    std::swap(p0, p1);
    dir = -1.0;
  }
  const double dxdy = (p1.x() - p0.x()) / (p1.y() - p0.y());
  double x = p0.x();
  const int y_begin = static_cast<int>(std::floor(p0.y()));
  const int y_end = std::min(rows_, static_cast<int>(std::ceil(p1.y())));
  for (int y = y_begin; y < y_end; ++y) {
    double* row = accum_.data() + static_cast<std::ptrdiff_t>(y) * acc_cols_;
    const double dy = std::min(static_cast<double>(y + 1), p1.y()) - std::max(static_cast<double>(y), p0.y());
    const double xnext = x + dxdy * dy;
    const double d = dy * dir;
    const double xa = std::min(x, xnext);
    const double xb = std::max(x, xnext);
    const double xa_floor = std::floor(xa);
    const int ia = static_cast<int>(xa_floor);
    const double xb_ceil = std::ceil(xb);
    const int ib = static_cast<int>(xb_ceil);
    if (ib <= ia + 1) {
      const double xmf = 0.5 * (x + xnext) - xa_floor;
      row[ia] += d - d * xmf;
      row[ia + 1] += d * xmf;
    } else {
      const double s = 1.0 / (xb - xa);
      const double xaf = xa - xa_floor;
      const double a0 = 0.5 * s * (1.0 - xaf) * (1.0 - xaf);
      const double xbf = xb - xb_ceil + 1.0;
      const double am = 0.5 * s * xbf * xbf;
      row[ia] += d * a0;
      if (ib == ia + 2) {
        row[ia + 1] += d * (1.0 - a0 - am);
      } else {
        const double a1 = s * (1.5 - xaf);
        row[ia + 1] += d * (a1 - a0);
        for (int xi = ia + 2; xi < ib - 1; ++xi) row[xi] += d * s;
        const double a2 = a1 + (ib - ia - 3) * s;
        row[ib - 1] += d * (1.0 - a2 - am);
      }
      row[ib] += d * am;
    }
    x = xnext;
  }
}

double polygon_area(std::span<const Eigen::Vector2d> p) {
  double a = 0.0;
  const std::size_t n = p.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& u = p[i];
    const auto& v = p[(i + 1) % n];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

Eigen::Vector2d polygon_centroid(std::span<const Eigen::Vector2d> p) {
  // Relative to the first vertex, to keep the cross products small.
  const Eigen::Vector2d o = p.empty() ? Eigen::Vector2d::Zero() : p[0];
  double a = 0.0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  const std::size_t n = p.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d u = p[i] - o;
    const Eigen::Vector2d v = p[(i + 1) % n] - o;
    const double cross = u.x() * v.y() - v.x() * u.y();
    a += cross;
    c += (u + v) * cross;
  }
  if (a == 0.0) return o;
  return o + c / (3.0 * a);
}

}  // namespace cdpr::sim
