#include "cdpr/scan/segment.hpp"

#include <cmath>

#include <Eigen/Dense>

namespace cdpr::scan {

Result<Segment> plane_segment(const PlaneView& image, const PlaneCalibration& plane, const TraceOptions& options,
                              std::size_t min_points) {
  if (image.width != plane.image_width || image.height != plane.image_height) {
    return fail("image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                " but the plane calibration is for " + std::to_string(plane.image_width) + "x" +
                std::to_string(plane.image_height));
  }
  const Trace t = extract_trace(image, options);
  std::vector<Eigen::Vector2d> px;
  Segment s;
  for (const auto& p : t.points) {
    if (!p.kept) continue;
    px.emplace_back(p.x, p.y);
    s.confidence.push_back(p.confidence);
  }
  if (px.size() < min_points) {
    return fail("no laser trace (" + std::to_string(px.size()) + " confident points, " + std::to_string(min_points) +
                " needed)");
  }
  s.points_mm = plane.to_plane(px);
  return s;
}

Result<CircleFit> fit_circle(const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& weights) {
  const std::size_t n = pts.size();
  if (n < 4) return fail("circle fit needs >= 4 points");
  auto w = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  // Algebraic (Kasa) start: x^2 + y^2 + D x + E y + F = 0.
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d r(pts[i].x(), pts[i].y(), 1.0);
    a += w(i) * r * r.transpose();
    b -= w(i) * r * pts[i].squaredNorm();
  }
  const Eigen::Vector3d d = a.ldlt().solve(b);
  Eigen::Vector3d q(-0.5 * d[0], -0.5 * d[1], 0.0);
  q[2] = std::sqrt(std::max(1e-12, q[0] * q[0] + q[1] * q[1] - d[2]));
  Eigen::Matrix3d jtj;
  double ssr = 0, sw = 0;
  for (int it = 0; it < 50; ++it) {
    jtj.setZero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    ssr = 0;
    sw = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d v = pts[i] - q.head<2>();
      const double len = std::max(1e-12, v.norm());
      const double r = len - q[2];
      const Eigen::Vector3d j(-v.x() / len, -v.y() / len, -1.0);
      jtj += w(i) * j * j.transpose();
      jtr += w(i) * j * r;
      ssr += w(i) * r * r;
      sw += w(i);
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    q += step;
    if (step.norm() < 1e-12) break;
  }
  if (!q.allFinite() || !(sw > 0)) return fail("circle fit did not converge");
  CircleFit c;
  c.centre = q.head<2>();
  c.radius = q[2];
  c.n = n;
  c.rms = std::sqrt(ssr / sw);
  // Covariance s^2 (J^T W J)^-1 with the weights normalised to the point count.
  const double s2 = ssr / sw * static_cast<double>(n) / static_cast<double>(n - 3);
  const Eigen::Matrix3d cov = (jtj * (static_cast<double>(n) / sw)).inverse() * s2;
  c.sigma_cx = std::sqrt(cov(0, 0));
  c.sigma_cy = std::sqrt(cov(1, 1));
  c.sigma_r = std::sqrt(cov(2, 2));
  return c;
}

}  // namespace cdpr::scan
