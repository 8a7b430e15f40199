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
  PlaneView cb{};  ///< the Cb plane (same size as cr), for mix_signal()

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

/// A per-pixel value of BGR pixels (`Value`: double operator()(const std::uint8_t* bgr)), sampled
/// bilinearly: luma (BT.601), excess red, or a chroma mix.
template <class Value>
struct BgrValueSignal {
  BgrView bgr;
  Value value{};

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
    const double e00 = value(r0), e01 = value(r0 + 3), e10 = value(r1), e11 = value(r1 + 3);
    const double top = e00 + fx * (e01 - e00), bot = e10 + fx * (e11 - e10);
    return top + fy * (bot - top);
  }
  int gw() const { return bgr.width; }
  int gh() const { return bgr.height; }
  double gsx() const { return 1.0; }
  double gsy() const { return 1.0; }
  double grid(int i, int j) const { return value(bgr.data + static_cast<std::ptrdiff_t>(j) * bgr.stride + 3 * i); }
};

struct BgrLumaValue {
  double operator()(const std::uint8_t* p) const { return bgr_luma(p); }
};
struct BgrExcessRedValue {
  double operator()(const std::uint8_t* p) const { return bgr_excess_red(p); }
};
/// 1.402 (a (Cr - 128) + b (Cb - 128)) of a BGR pixel: Cr - 128 = 0.713 (R - Y), Cb - 128 =
/// 0.564 (B - Y) (see CrCbSignal).
struct BgrCrCbValue {
  double a = 1, b = 0;
  double operator()(const std::uint8_t* p) const {
    const double y = bgr_luma(p);
    return 1.402 * (a * 0.713 * (p[2] - y) + b * 0.564 * (p[0] - y));
  }
};

using BgrLumaSignal = BgrValueSignal<BgrLumaValue>;
using BgrSignal = BgrValueSignal<BgrExcessRedValue>;
using BgrCrCbSignal = BgrValueSignal<BgrCrCbValue>;

/// A linear chroma signal 1.402 (a (Cr - 128) + b (Cb - 128)), (a, b) a unit vector: zero on
/// every grey whatever (a, b), and with (a, b) normal to a colour's chroma, constant across that
/// colour and grey too (see null_colour in refine.cpp). (1, 0) is the excess red E.
struct CrCbSignal {
  CrSignal c;  ///< geometry and both planes
  double a = 1, b = 0;

  bool sample(double x, double y, double& e) const {
    const double xc = (x + 0.5) * c.rx - 0.5, yc = (y + 0.5) * c.ry - 0.5;
    if (!(xc >= 0 && yc >= 0 && xc < c.cr.width - 1 && yc < c.cr.height - 1)) return false;
    e = at(x, y);
    return true;
  }
  double at(double x, double y) const {  // unchecked, see CrSignal::at
    const double xc = (x + 0.5) * c.rx - 0.5, yc = (y + 0.5) * c.ry - 0.5;
    const int x0 = static_cast<int>(xc), y0 = static_cast<int>(yc);
    const double fx = xc - x0, fy = yc - y0;
    auto bilinear = [&](const PlaneView& p) {
      const std::uint8_t* r0 = p.row(y0) + x0;
      const std::uint8_t* r1 = r0 + p.stride;
      const double top = r0[0] + fx * (r0[1] - r0[0]), bot = r1[0] + fx * (r1[1] - r1[0]);
      return top + fy * (bot - top) - 128.0;
    };
    return 1.402 * (a * bilinear(c.cr) + b * bilinear(c.cb));
  }
  int gw() const { return c.cr.width; }
  int gh() const { return c.cr.height; }
  double gsx() const { return c.rx; }
  double gsy() const { return c.ry; }
  double grid(int i, int j) const { return 1.402 * (a * (c.cr.row(j)[i] - 128.0) + b * (c.cb.row(j)[i] - 128.0)); }
};

/// The chroma signal (a, b) of the planes or pixels an excess-red signal reads; has_mix: whether
/// it can be read (a CrSignal without its Cb plane cannot).
inline CrCbSignal mix_signal(const CrSignal& s, double a, double b) { return {s, a, b}; }
inline BgrCrCbSignal mix_signal(const BgrSignal& s, double a, double b) { return {s.bgr, BgrCrCbValue{a, b}}; }
inline bool has_mix(const CrSignal& s) { return s.cb.data != nullptr && s.cb.width == s.cr.width && s.cb.height == s.cr.height; }
inline bool has_mix(const BgrSignal&) { return true; }

}  // namespace cdpr::vision::detail
