// The four lines of a fronto-parallel square constrained to one angle and one side length.
#include <algorithm>
#include <cmath>

#include "refine.hpp"

namespace cdpr::vision::detail {

void constrain_to_square(SquareFit& fit, double sx, double sy, Point2 pp, const CameraIntrinsics* cam) {
  constexpr double kHalfPi = 1.5707963267948966;
  constexpr double kMaxSideAngleRad = 0.01;
  auto to_q = [&](Point2 p) { return Point2{pp.x + sx * (p.x - pp.x), pp.y + sy * (p.y - pp.y)}; };
  // Corners in square-pixel space; side k runs from corner k to corner k + 1.
  std::array<Point2, 4> cq;
  for (std::size_t k = 0; k < 4; ++k) cq[k] = to_q(fit.corners_ideal[k]);
  std::array<double, 4> w{}, d{};
  double phi0 = 0, sw = 0, dsum = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    // Outward normal of side k from its corners (TL, TR, BR, BL on screen: outward = (dy, -dx)).
    const Point2 a = cq[k], b = cq[(k + 1) % 4];
    const double phi = std::atan2(-(b.x - a.x), b.y - a.y) - static_cast<double>(k) * kHalfPi;
    if (k == 0) phi0 = phi;
    d[k] = std::remainder(phi - phi0, 2 * kHalfPi * 2);
  }
  // Equal weights: the lines' sigmas from their residual spread miss JPEG's correlated errors
  // (weighting by them was measured worse on data/frames); equal weights also keep the centre
  // exactly where the four lines put it. But a side whose angle is off the others' by more than
  // kMaxSideAngleRad (1 px over a 100 px side) was not measured right (another edge, clutter it
  // took for the edge): it gets no weight, when it is the only one.
  std::array<double, 4> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  const double med = 0.5 * (sorted[1] + sorted[2]);
  int off_sides = 0;
  for (std::size_t k = 0; k < 4; ++k) off_sides += std::abs(d[k] - med) > kMaxSideAngleRad ? 1 : 0;
  for (std::size_t k = 0; k < 4; ++k) {
    w[k] = off_sides == 1 && std::abs(d[k] - med) > kMaxSideAngleRad ? 0.0 : 1.0;
    dsum += w[k] * d[k];
    sw += w[k];
  }
  const double theta = phi0 + dsum / sw;  // outward normal angle of the top side
  // Offsets of the sides at their midpoints along the common normals; then o (centre) and h
  // (half side) from c_k = n_k . o + h by weighted least squares in (a, b, h) with
  // a = n0 . o, b = n1 . o: c0 = a + h, c1 = b + h, c2 = -a + h, c3 = -b + h.
  std::array<Point2, 4> n;
  std::array<double, 4> c{};
  for (std::size_t k = 0; k < 4; ++k) {
    const double ang = theta + static_cast<double>(k) * kHalfPi;
    n[k] = {std::cos(ang), std::sin(ang)};
    const Point2 m{0.5 * (cq[k].x + cq[(k + 1) % 4].x), 0.5 * (cq[k].y + cq[(k + 1) % 4].y)};
    c[k] = n[k].x * m.x + n[k].y * m.y;
  }
  // Normal equations (symmetric 3x3) of rows [1 0 1] [0 1 1] [-1 0 1] [0 -1 1].
  const double A00 = w[0] + w[2], A11 = w[1] + w[3], A22 = w[0] + w[1] + w[2] + w[3];
  const double A02 = w[0] - w[2], A12 = w[1] - w[3];
  const double b0 = w[0] * c[0] - w[2] * c[2], b1 = w[1] * c[1] - w[3] * c[3];
  const double b2 = w[0] * c[0] + w[1] * c[1] + w[2] * c[2] + w[3] * c[3];
  // Eliminate a and b: h (A22 - A02^2/A00 - A12^2/A11) = b2 - A02 b0/A00 - A12 b1/A11.
  const double den = A22 - A02 * A02 / A00 - A12 * A12 / A11;
  if (!(std::abs(den) > 1e-12)) return;
  const double h = (b2 - A02 * b0 / A00 - A12 * b1 / A11) / den;
  const double av = (b0 - A02 * h) / A00, bv = (b1 - A12 * h) / A11;
  const double off[4] = {av + h, bv + h, -av + h, -bv + h};
  // Back to ideal pixels: the line n . q = off through q = S (p - pp) + pp.
  std::array<Line, 4> lines;
  for (std::size_t k = 0; k < 4; ++k) {
    const double nx = n[k].x * sx, ny = n[k].y * sy;
    const double cc = off[k] - n[k].x * pp.x - n[k].y * pp.y + nx * pp.x + ny * pp.y;
    const double norm = std::hypot(nx, ny);
    lines[k] = {nx / norm, ny / norm, cc / norm};
  }
  SquareFit out = fit;
  if (!finish_geometry(lines, cam, out)) return;
  // A side the square moved by more than its sigma was off the others: that shift is part of
  // its uncertainty.
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 m{0.5 * (fit.corners_ideal[k].x + fit.corners_ideal[(k + 1) % 4].x),
                   0.5 * (fit.corners_ideal[k].y + fit.corners_ideal[(k + 1) % 4].y)};
    const Line& l = out.lines[k];
    out.line_sigma_px[k] = std::hypot(fit.line_sigma_px[k], l.nx * m.x + l.ny * m.y - l.c);
  }
  fit = out;
}

namespace {

// Line n . p = c of the ideal image in square-pixel coordinates q = pp + s (p - pp).
Line to_square_px(const Line& l, double sx, double sy, Point2 pp) {
  const double nx = l.nx / sx, ny = l.ny / sy;
  const double c = l.c - l.nx * pp.x - l.ny * pp.y + nx * pp.x + ny * pp.y;
  const double norm = std::hypot(nx, ny);
  return {nx / norm, ny / norm, c / norm};
}

// How far from square four outward lines are: the top-bottom separation minus the left-right
// one, each measured through the point o (px).
double squareness(const std::array<Line, 4>& l, Point2 o) {
  auto reach = [&](const Line& x) { return x.c - (x.nx * o.x + x.ny * o.y); };
  return (reach(l[0]) + reach(l[2])) - (reach(l[1]) + reach(l[3]));
}

}  // namespace

void choose_square_sides(SquareFit& fit, double sx, double sy, Point2 pp, const CameraIntrinsics* cam) {
  // A choice must make the square squarer by more than this, px: twice the noise of a
  // separation's difference on clean frames (~0.05 px), well below a disagreement.
  constexpr double kMinGainPx = 0.15;
  int nd = 0;
  for (const bool d : fit.disagree) nd += d ? 1 : 0;
  if (nd == 0) return;
  const Point2 o{pp.x + sx * (fit.center_ideal.x - pp.x), pp.y + sy * (fit.center_ideal.y - pp.y)};
  std::array<Line, 4> q, alt[2];
  for (std::size_t k = 0; k < 4; ++k) {
    q[k] = to_square_px(fit.lines[k], sx, sy, pp);
    alt[0][k] = to_square_px(fit.chroma_lines[k], sx, sy, pp);
    alt[1][k] = to_square_px(fit.luma_lines[k], sx, sy, pp);
  }
  const double merged = std::abs(squareness(q, o));
  double best = merged;
  int best_combo = -1;
  // Each disagreeing side takes its excess-red (bit 0) or its luma line (bit 1).
  for (int combo = 0; combo < (1 << nd); ++combo) {
    std::array<Line, 4> t = q;
    for (std::size_t k = 0, bit = 0; k < 4; ++k) {
      if (fit.disagree[k]) t[k] = alt[(combo >> bit++) & 1][k];
    }
    const double v = std::abs(squareness(t, o));
    if (v < best) best = v, best_combo = combo;
  }
  if (best_combo < 0 || best > merged - kMinGainPx) return;
  std::array<Line, 4> lines = fit.lines;
  for (std::size_t k = 0, bit = 0; k < 4; ++k) {
    if (fit.disagree[k]) lines[k] = ((best_combo >> bit++) & 1) ? fit.luma_lines[k] : fit.chroma_lines[k];
  }
  SquareFit out = fit;
  if (finish_geometry(lines, cam, out)) fit = out;
}

}  // namespace cdpr::vision::detail
