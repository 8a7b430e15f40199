// Internal: the unclipped excess-red signal E = R - Y (BT.601) sampled bilinearly at
// full-resolution pixel coordinates, from the Cr plane or from BGR pixels. Edges are located on
// this signal, never on the 8-bit clipped threshold image.
//
// Each signal is also a grid of its own samples (`grid(i, j)`, `gw` x `gh`; full-resolution
// x = (i + 0.5) / gsx - 0.5, likewise y), read without interpolation: profiles across a side
// within 30 degrees of an axis run along the grid's columns or rows (refine.cpp).
#pragma once

#include <cmath>
#include <cstdint>

#include "cdpr/core/image.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision::detail {

/// E from the Cr plane: R - Y = 1.402 (Cr - 128) for full-range BT.601. The chroma plane may be
/// subsampled; JPEG (JFIF) sites chroma samples at the centre of the luma pixels they cover.
struct CrSignal {
  PlaneView cr;
  double rx = 1, ry = 1;  ///< chroma samples per luma pixel
  int full_width = 0, full_height = 0;

  bool sample(double x, double y, double& e) const {
    const double xc = (x + 0.5) * rx - 0.5, yc = (y + 0.5) * ry - 0.5;
    if (!(xc >= 0 && yc >= 0 && xc < cr.width - 1 && yc < cr.height - 1)) return false;
    e = at_chroma(xc, yc);
    return true;
  }
  /// Without the bounds check: (x, y) must lie between two points sample() accepted (the valid
  /// region is a box, so a segment between two valid points stays valid).
  double at(double x, double y) const { return at_chroma((x + 0.5) * rx - 0.5, (y + 0.5) * ry - 0.5); }
  double at_chroma(double xc, double yc) const {
    const int x0 = static_cast<int>(xc), y0 = static_cast<int>(yc);
    const double fx = xc - x0, fy = yc - y0;
    const std::uint8_t* r0 = cr.row(y0) + x0;
    const std::uint8_t* r1 = r0 + cr.stride;
    const double top = r0[0] + fx * (r0[1] - r0[0]);
    const double bot = r1[0] + fx * (r1[1] - r1[0]);
    return 1.402 * (top + fy * (bot - top) - 128.0);
  }
  int gw() const { return cr.width; }
  int gh() const { return cr.height; }
  double gsx() const { return rx; }
  double gsy() const { return ry; }
  double grid(int i, int j) const { return 1.402 * (cr.row(j)[i] - 128.0); }
};

/// Luma alone (full resolution). Its step at a landmark edge may have either sign (red paper is
/// darker than a white platform, lighter than a black pulley); the edge locator does not care.
struct LumaSignal {
  PlaneView y;

  bool sample(double x, double yy, double& e) const {
    if (!(x >= 0 && yy >= 0 && x < y.width - 1 && yy < y.height - 1)) return false;
    e = at(x, yy);
    return true;
  }
  double at(double x, double yy) const {  // unchecked, see CrSignal::at
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(yy);
    const double fx = x - x0, fy = yy - y0;
    const std::uint8_t* r0 = y.row(y0) + x0;
    const std::uint8_t* r1 = r0 + y.stride;
    const double top = r0[0] + fx * (r0[1] - r0[0]);
    const double bot = r1[0] + fx * (r1[1] - r1[0]);
    return top + fy * (bot - top);
  }
  int gw() const { return y.width; }
  int gh() const { return y.height; }
  double gsx() const { return 1.0; }
  double gsy() const { return 1.0; }
  double grid(int i, int j) const { return y.row(j)[i]; }
};

inline double bgr_luma(const std::uint8_t* p) { return 0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]; }
inline double bgr_excess_red(const std::uint8_t* p) { return 0.701 * p[2] - 0.587 * p[1] - 0.114 * p[0]; }

/// A per-pixel value of BGR pixels, sampled bilinearly: luma (BT.601) or excess red.
template <double (*Value)(const std::uint8_t*)>
struct BgrValueSignal {
  BgrView bgr;

  bool sample(double x, double y, double& e) const {
    if (!(x >= 0 && y >= 0 && x < bgr.width - 1 && y < bgr.height - 1)) return false;
    e = at(x, y);
    return true;
  }
  double at(double x, double y) const {  // unchecked, see CrSignal::at
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const double fx = x - x0, fy = y - y0;
    const std::uint8_t* r0 = bgr.data + static_cast<std::ptrdiff_t>(y0) * bgr.stride + 3 * x0;
    const std::uint8_t* r1 = r0 + bgr.stride;
    const double e00 = Value(r0), e01 = Value(r0 + 3), e10 = Value(r1), e11 = Value(r1 + 3);
    const double top = e00 + fx * (e01 - e00), bot = e10 + fx * (e11 - e10);
    return top + fy * (bot - top);
  }
  int gw() const { return bgr.width; }
  int gh() const { return bgr.height; }
  double gsx() const { return 1.0; }
  double gsy() const { return 1.0; }
  double grid(int i, int j) const { return Value(bgr.data + static_cast<std::ptrdiff_t>(j) * bgr.stride + 3 * i); }
};

using BgrLumaSignal = BgrValueSignal<&bgr_luma>;
using BgrSignal = BgrValueSignal<&bgr_excess_red>;

}  // namespace cdpr::vision::detail
