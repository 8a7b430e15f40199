#include "blobs.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::vision::detail {

namespace {

double dist(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

// The full-resolution point a cell stands for (its centre).
Point2 cell_center_px(double cx, double cy) {
  return {cx * kCellPx + 0.5 * (kCellPx - 1), cy * kCellPx + 0.5 * (kCellPx - 1)};
}

}  // namespace

void BlobFinder::set_threshold(int t) {
  // Smallest Cr with 1.402 (Cr - 128) >= t.
  cr_threshold_ = 128 + static_cast<int>(std::ceil(t / 1.402 - 1e-9));
  bgr_threshold_x1000_ = 1000 * t;
}

bool BlobFinder::build_from_cr(const PlaneView& cr, const PlaneView& cb, int full_width, int full_height, CellRect r) {
  rect_ = r;
  if (r.w <= 0 || r.h <= 0) return false;
  mask_.resize(static_cast<std::size_t>(r.w) * static_cast<std::size_t>(r.h));
  // Chroma index nearest a cell's centre; the fixed-point steps avoid a division per sample.
  const double rx = chroma_per_luma(cr.width, full_width), ry = chroma_per_luma(cr.height, full_height);
  const auto t = static_cast<std::uint8_t>(std::min(cr_threshold_, 255));
  for (int j = 0; j < r.h; ++j) {
    const Point2 c = cell_center_px(r.x, r.y + j);
    const int yc = std::clamp(static_cast<int>((c.y + 0.5) * ry), 0, cr.height - 1);
    const std::uint8_t* src = cr.row(yc);
    const std::uint8_t* src_b = cb.row(yc);
    std::uint8_t* dst = mask_.data() + static_cast<std::ptrdiff_t>(j) * r.w;
    const double step = kCellPx * rx;
    const double x_first = (c.x + 0.5) * rx;
    if (step == 2.0) {  // 4:2:0 and 4:2:2: every second chroma sample
      const int x0 = std::clamp(static_cast<int>(x_first), 0, cr.width - 1);
      const std::uint8_t* s = src + x0;
      const std::uint8_t* sb = src_b + x0;
      const int n = std::min(r.w, (cr.width - 1 - static_cast<int>(x_first)) / 2 + 1);
      for (int i = 0; i < n; ++i) dst[i] = static_cast<std::uint8_t>((s[2 * i] >= t) & red_hue(s[2 * i] - 128, sb[2 * i] - 128));
      for (int i = std::max(n, 0); i < r.w; ++i) dst[i] = 0;
    } else {
      for (int i = 0; i < r.w; ++i) {
        const int xc = static_cast<int>(x_first + i * step);
        dst[i] = (xc < cr.width && src[xc] >= t && red_hue(src[xc] - 128, src_b[xc] - 128)) ? 1 : 0;
      }
    }
  }
  return true;
}

bool BlobFinder::build_from_bgr(const BgrView& bgr, CellRect r) {
  rect_ = r;
  if (r.w <= 0 || r.h <= 0) return false;
  mask_.resize(static_cast<std::size_t>(r.w) * static_cast<std::size_t>(r.h));
  const int off = kCellPx / 2;
  for (int j = 0; j < r.h; ++j) {
    const int y = std::min((r.y + j) * kCellPx + off, bgr.height - 1);
    const std::uint8_t* row = bgr.data + static_cast<std::ptrdiff_t>(y) * bgr.stride;
    std::uint8_t* dst = mask_.data() + static_cast<std::ptrdiff_t>(j) * r.w;
    for (int i = 0; i < r.w; ++i) {
      const int x = std::min((r.x + i) * kCellPx + off, bgr.width - 1);
      const std::uint8_t* p = row + 3 * x;
      // 1000 E = 701 R - 587 G - 114 B, exact in integers.
      const int e = 701 * p[2] - 587 * p[1] - 114 * p[0];
      // 1000 (Cr - 128) and 1000 (Cb - 128), BT.601 full range.
      const int crv = 500 * p[2] - 419 * p[1] - 81 * p[0], cbv = -169 * p[2] - 331 * p[1] + 500 * p[0];
      dst[i] = e >= bgr_threshold_x1000_ && red_hue(crv, cbv) ? 1 : 0;
    }
  }
  return true;
}

// Red, not orange: red paper's chroma points along +Cr (Cr - 128 about 3x 128 - Cb), orange, wood
// and tan about as much along -Cb as along +Cr. Both scale with the light, so the ratio holds in
// dim light, where an orange beside a landmark has as much excess red as the paper.
bool BlobFinder::red_hue(int cr, int cb) { return 2 * cr >= -3 * cb; }

int BlobFinder::find(int i) {
  while (runs_[static_cast<std::size_t>(i)].parent != i) {
    auto& r = runs_[static_cast<std::size_t>(i)];
    r.parent = runs_[static_cast<std::size_t>(r.parent)].parent;
    i = r.parent;
  }
  return i;
}

// Runs of red cells per row, bridging gaps of up to `gap` cells, linked (union-find) with the
// runs of the previous 1 + gap rows they touch. False on an absurd number of runs.
bool BlobFinder::collect_runs(int gap) {
  runs_.clear();
  const int w = rect_.w, h = rect_.h;
  if (runs_.capacity() < 4096) runs_.reserve(4096);
  row_begin_.resize(static_cast<std::size_t>(h) + 1);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* m = mask_.data() + static_cast<std::ptrdiff_t>(y) * w;
    row_begin_[static_cast<std::size_t>(y)] = static_cast<int>(runs_.size());
    int x = 0;
    while (x < w) {
      while (x < w && !m[x]) ++x;
      if (x >= w) break;
      const int x0 = x;
      int x1 = x;
      // A run continues across gaps of up to `gap` cells.
      while (x < w) {
        while (x < w && m[x]) ++x;
        x1 = x - 1;
        int g = x;
        while (g < w && !m[g] && g - x < gap) ++g;
        if (g < w && m[g] && g > x) {
          x = g;
          continue;
        }
        break;
      }
      const int idx = static_cast<int>(runs_.size());
      if (runs_.size() >= 1u << 20) return false;
      runs_.push_back({y, x0, x1, idx});
      link_with_rows_above(idx, gap);
    }
  }
  row_begin_[static_cast<std::size_t>(h)] = static_cast<int>(runs_.size());
  return true;
}

// Link run idx with the runs of the previous 1 + gap rows it touches (8-connectivity across
// bridged rows).
void BlobFinder::link_with_rows_above(int idx, int gap) {
  const Run& run = runs_[static_cast<std::size_t>(idx)];
  const int y = run.y, x0 = run.x0, x1 = run.x1;
  for (int py = std::max(0, y - 1 - gap); py < y; ++py) {
    const int end = py + 1 < y ? row_begin_[static_cast<std::size_t>(py) + 1] : row_begin_[static_cast<std::size_t>(y)];
    for (int p = row_begin_[static_cast<std::size_t>(py)]; p < end; ++p) {
      const Run& pr = runs_[static_cast<std::size_t>(p)];
      if (pr.x1 < x0 - 1) continue;
      if (pr.x0 > x1 + 1) break;
      const int a = find(p), b = find(idx);
      if (a != b) runs_[static_cast<std::size_t>(std::max(a, b))].parent = std::min(a, b);
    }
  }
}

// Per root: area, box and the diagonal extremes (coarse corners), into acc_ and ext_.
void BlobFinder::accumulate_roots() {
  root_blob_.assign(runs_.size(), -1);
  acc_.clear();
  auto& ext = ext_;
  ext.clear();
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    const Run& r = runs_[i];
    const int root = find(static_cast<int>(i));
    int& bi = root_blob_[static_cast<std::size_t>(root)];
    if (bi < 0) {
      bi = static_cast<int>(acc_.size());
      Blob b;
      b.x0 = r.x0;
      b.x1 = r.x1;
      b.y0 = b.y1 = r.y;
      acc_.push_back(b);
      ext.push_back({Extreme{r.x0 + r.y, r.x0, r.y}, Extreme{r.x1 - r.y, r.x1, r.y},
                     Extreme{r.x1 + r.y, r.x1, r.y}, Extreme{r.y - r.x0, r.x0, r.y}});
    }
    Blob& b = acc_[static_cast<std::size_t>(bi)];
    auto& e = ext[static_cast<std::size_t>(bi)];
    b.area_cells += r.x1 - r.x0 + 1;
    b.x0 = std::min(b.x0, r.x0);
    b.x1 = std::max(b.x1, r.x1);
    b.y1 = std::max(b.y1, r.y);
    if (r.x0 + r.y < e[0].v) e[0] = {r.x0 + r.y, r.x0, r.y};      // top-left: min x + y
    if (r.x1 - r.y > e[1].v) e[1] = {r.x1 - r.y, r.x1, r.y};      // top-right: max x - y
    if (r.x1 + r.y > e[2].v) e[2] = {r.x1 + r.y, r.x1, r.y};      // bottom-right: max x + y
    if (r.y - r.x0 > e[3].v) e[3] = {r.y - r.x0, r.x0, r.y};      // bottom-left: max y - x
  }
}

// Blobs of at least min_cells, with their corner cells, fill and side ratio, in frame cells.
void BlobFinder::emit_blobs(int min_cells, std::vector<Blob>& out) const {
  for (std::size_t bi = 0; bi < acc_.size(); ++bi) {
    Blob b = acc_[bi];
    if (b.area_cells < min_cells) continue;
    const auto& e = ext_[bi];
    double area2 = 0, perim = 0;
    std::array<Point2, 4> cells;
    for (int k = 0; k < 4; ++k) cells[static_cast<std::size_t>(k)] = {double(e[static_cast<std::size_t>(k)].x), double(e[static_cast<std::size_t>(k)].y)};
    double smin = 1e18, smax = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const Point2 a = cells[k], c = cells[(k + 1) % 4];
      area2 += a.x * c.y - c.x * a.y;
      const double s = dist(a, c);
      perim += s;
      smin = std::min(smin, s);
      smax = std::max(smax, s);
      b.corners_px[k] = cell_center_px(a.x + rect_.x, a.y + rect_.y);
    }
    // Pick-like count of the cells a quadrilateral through the corner cells' centres covers.
    b.fill = b.area_cells / (std::abs(area2) / 2 + perim / 2 + 1);
    b.side_ratio = (smax + 1) / (smin + 1);
    b.side_px = (perim / 4 + 1) * kCellPx;
    b.x0 += rect_.x;
    b.x1 += rect_.x;
    b.y0 += rect_.y;
    b.y1 += rect_.y;
    out.push_back(b);
  }
}

bool BlobFinder::label(int min_cells, int gap, std::vector<Blob>& out) {
  out.clear();
  if (!collect_runs(gap)) return false;
  accumulate_roots();
  emit_blobs(min_cells, out);
  return true;
}

}  // namespace cdpr::vision::detail
