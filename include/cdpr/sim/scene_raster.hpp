// Exact area coverage of a polygon on the pixel grid, for anti-aliased rendering with known
// ground truth: coverage(x, y) is the area of the polygon inside pixel (x, y)'s square
// [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5] (OpenCV's convention: integer coordinates are pixel
// centres). Signed-area accumulation (the font-rasteriser method), in double precision, so the
// coverage is exact to rounding (~1e-12 px^2), not a supersampled estimate.
// Not thread-safe per object; one rasteriser per thread. Pixel units throughout.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace cdpr::sim {

/// Coverage of one polygon on a window of the image grid.
class CoverageRaster {
 public:
  /// Rasterises a simple polygon (any orientation; vertices in pixels). The window is the
  /// polygon's bounding box clipped to [0, width) x [0, height); coverage outside it is zero.
  void rasterize(std::span<const Eigen::Vector2d> polygon_px, int width, int height);

  /// Window origin and size (pixels); empty when the polygon misses the image.
  int x0() const { return x0_; }
  int y0() const { return y0_; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  /// Coverage in [0, 1] of pixel (x0 + c, y0 + r).
  double at(int c, int r) const { return coverage_[static_cast<std::size_t>(r * cols_ + c)]; }

 private:
  int x0_ = 0, y0_ = 0, cols_ = 0, rows_ = 0;
  int acc_cols_ = 0;
  std::vector<double> accum_;
  std::vector<double> coverage_;
  std::vector<Eigen::Vector2d> clipped_;
  std::vector<Eigen::Vector2d> scratch_;

  void add_edge(Eigen::Vector2d a, Eigen::Vector2d b);
};

/// Signed area (shoelace, px^2; positive for clockwise-in-image = counter-clockwise with y up).
double polygon_area(std::span<const Eigen::Vector2d> polygon);
/// Area centroid of a simple polygon.
Eigen::Vector2d polygon_centroid(std::span<const Eigen::Vector2d> polygon);

}  // namespace cdpr::sim
