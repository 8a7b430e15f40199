// Internal: red blobs on a decimated grid (one cell = kCellPx x kCellPx full-resolution pixels,
// one sample per cell), for finding landmarks only (never for measuring them). Run-length
// labelling with union-find that bridges small gaps, so a thin dark cable does not split a landmark. Buffers grow to the
// largest region seen and are then reused: no allocation per frame.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision::detail {

inline constexpr int kCellPx = 4;

/// A region of the frame in cells.
struct CellRect {
  int x = 0, y = 0, w = 0, h = 0;
};

struct Blob {
  int area_cells = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< bounding box, cells (inclusive)
  std::array<Point2, 4> corners_px;    ///< coarse TL, TR, BR, BL (diagonal extremes), full-res px
  double side_px = 0;                  ///< mean coarse side
  double fill = 0;                     ///< area / area of the coarse quadrilateral
  double side_ratio = 0;               ///< longest / shortest coarse side
};

class BlobFinder {
 public:
  /// Cr threshold equivalent of an excess-red threshold: 1.402 (Cr - 128) >= t.
  void set_threshold(int excess_red_threshold);

  /// Samples region `r` (cells) of the frame into the mask. Returns false if r is empty.
  /// A cell is red when its excess red reaches the threshold and its hue is red, not orange
  /// (Cr - 128 at least 1.5 (128 - Cb)).
  bool build_from_cr(const PlaneView& cr, const PlaneView& cb, int full_width, int full_height, CellRect r);
  bool build_from_bgr(const BgrView& bgr, CellRect r);
  /// Labels the mask, bridging dark gaps of up to `gap` cells along rows and columns (a cable
  /// crossing a landmark must not split it); keeps blobs of at least min_cells. False if the
  /// mask has an absurd number of runs (a frame of noise).
  bool label(int min_cells, int gap, std::vector<Blob>& out);

 private:
  struct Run {
    int y, x0, x1, parent;
  };
  struct Extreme {
    int v, x, y;
  };
  int find(int i);
  bool collect_runs(int gap);
  void link_with_rows_above(int idx, int gap);
  void accumulate_roots();
  void emit_blobs(int min_cells, std::vector<Blob>& out) const;
  static bool red_hue(int cr, int cb);

  int cr_threshold_ = 156;
  int bgr_threshold_x1000_ = 38000;
  CellRect rect_;
  std::vector<std::uint8_t> mask_, tmp_;
  std::vector<Run> runs_;
  std::vector<int> root_blob_;
  std::vector<Blob> acc_;
  std::vector<std::array<Extreme, 4>> ext_;
  std::vector<int> row_begin_;
};

}  // namespace cdpr::vision::detail
