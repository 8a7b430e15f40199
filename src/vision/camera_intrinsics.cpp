#include "cdpr/vision/camera_intrinsics.hpp"

#include <cmath>

namespace cdpr::vision {

namespace {

// OpenCV's rational + tangential model on normalised coordinates.
Point2 apply_distortion(const std::array<double, 8>& d, Point2 p) {
  const double r2 = p.x * p.x + p.y * p.y;
  const double r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1 + d[0] * r2 + d[1] * r4 + d[4] * r6) / (1 + d[5] * r2 + d[6] * r4 + d[7] * r6);
  return {p.x * radial + 2 * d[2] * p.x * p.y + d[3] * (r2 + 2 * p.x * p.x),
          p.y * radial + d[2] * (r2 + 2 * p.y * p.y) + 2 * d[3] * p.x * p.y};
}

}  // namespace

bool CameraIntrinsics::has_distortion() const {
  for (double v : dist) {
    if (v != 0) return true;
  }
  return false;
}

Point2 CameraIntrinsics::distort(Point2 px) const {
  const Point2 n = normalized(px);
  const Point2 d = apply_distortion(dist, n);
  return {d.x * fx + cx, d.y * fy + cy};
}

Point2 CameraIntrinsics::undistort(Point2 px) const {
  const Point2 target = normalized(px);
  // Newton on distort(p) = target with a numerical Jacobian: converges to 1e-12 in a few steps
  // for any lens a webcam has (OpenCV's fixed-point loop stops at ~1e-4 px near the edges).
  Point2 p = target;
  for (int it = 0; it < 20; ++it) {
    const Point2 f = apply_distortion(dist, p);
    const double ex = f.x - target.x, ey = f.y - target.y;
    if (std::abs(ex) + std::abs(ey) < 1e-14) break;
    const double h = 1e-7;
    const Point2 fxp = apply_distortion(dist, {p.x + h, p.y});
    const Point2 fyp = apply_distortion(dist, {p.x, p.y + h});
    const double a = (fxp.x - f.x) / h, b = (fyp.x - f.x) / h;
    const double c = (fxp.y - f.y) / h, d = (fyp.y - f.y) / h;
    const double det = a * d - b * c;
    if (std::abs(det) < 1e-12) break;
    p.x -= (d * ex - b * ey) / det;
    p.y -= (-c * ex + a * ey) / det;
  }
  return {p.x * fx + cx, p.y * fy + cy};
}

}  // namespace cdpr::vision
