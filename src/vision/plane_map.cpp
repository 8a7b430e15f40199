#include "plane_map.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace cdpr::vision::detail {

namespace {

void finish_stats(const Correspondences& c, PlaneMap& m) {
  double sx = 0, sy = 0, r2 = 0;
  for (int i = 0; i < c.n; ++i) {
    sx += c.image_px[static_cast<std::size_t>(i)].x;
    sy += c.image_px[static_cast<std::size_t>(i)].y;
  }
  m.centroid_px = {sx / c.n, sy / c.n};
  double spread = 0;
  for (int i = 0; i < c.n; ++i) {
    const Point2 p = m.to_image(c.world_mm[static_cast<std::size_t>(i)]);
    const Point2 q = c.image_px[static_cast<std::size_t>(i)];
    r2 += (p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y);
    spread += (q.x - m.centroid_px.x) * (q.x - m.centroid_px.x) + (q.y - m.centroid_px.y) * (q.y - m.centroid_px.y);
  }
  m.n = c.n;
  m.rms_px = std::sqrt(r2 / c.n);
  m.spread_px = std::sqrt(spread / c.n);
  // Local scale at the centroid: |dH/dworld| there.
  const Eigen::Vector3d w0 = m.H.inverse() * Eigen::Vector3d(m.centroid_px.x, m.centroid_px.y, 1);
  const Point2 w{w0.x() / w0.z(), w0.y() / w0.z()};
  const Point2 a = m.to_image(w), bx = m.to_image({w.x + 1, w.y}), by = m.to_image({w.x, w.y + 1});
  m.scale_px_per_mm = 0.5 * (std::hypot(bx.x - a.x, bx.y - a.y) + std::hypot(by.x - a.x, by.y - a.y));
}

}  // namespace

Point2 PlaneMap::to_image(Point2 w) const {
  const Eigen::Vector3d p = H * Eigen::Vector3d(w.x, w.y, 1);
  return {p.x() / p.z(), p.y() / p.z()};
}

Point2 PlaneMap::to_world(Point2 px, double z_mm) const {
  if (kind == MapKind::Pose && cam) {
    // Ray through the pixel, intersected with the plane z = z_mm (world frame).
    const Point2 nrm = cam->normalized(px);
    const Eigen::Vector3d dir = R.transpose() * Eigen::Vector3d(nrm.x, nrm.y, 1);
    const Eigen::Vector3d centre = -R.transpose() * t;
    const double lambda = (z_mm - centre.z()) / dir.z();
    const Eigen::Vector3d p = centre + lambda * dir;
    return {p.x(), p.y()};
  }
  Point2 q = px;
  if (z_mm != 0 && distance_mm > 0) {
    // Fronto-parallel camera: a point at depth D + z images (D + z) / D times closer to the
    // principal point's ray than the same (x, y) at depth D.
    const double k = (distance_mm + z_mm) / distance_mm;
    q = {principal_px.x + (px.x - principal_px.x) * k, principal_px.y + (px.y - principal_px.y) * k};
  }
  const Eigen::Vector3d w = H.inverse() * Eigen::Vector3d(q.x, q.y, 1);
  return {w.x() / w.z(), w.y() / w.z()};
}

bool fit_similarity(const Correspondences& c, PlaneMap& m) {
  if (c.n < 2) return false;
  // u = a X - b Y + tx, v = b X + a Y + ty, linear least squares (normal equations, 4x4).
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const Point2 w = c.world_mm[static_cast<std::size_t>(i)], p = c.image_px[static_cast<std::size_t>(i)];
    const Eigen::Vector4d ru(w.x, -w.y, 1, 0), rv(w.y, w.x, 0, 1);
    A += ru * ru.transpose() + rv * rv.transpose();
    rhs += ru * p.x + rv * p.y;
  }
  const Eigen::Vector4d x = A.ldlt().solve(rhs);
  if (!x.allFinite()) return false;
  m.kind = MapKind::Similarity;
  m.H << x(0), -x(1), x(2), x(1), x(0), x(3), 0, 0, 1;
  m.params = 4;
  finish_stats(c, m);
  return true;
}

bool fit_homography(const Correspondences& c, PlaneMap& m) {
  if (c.n < 4) return false;
  // Normalised DLT (Hartley), then Gauss-Newton on the image residuals (h33 = 1).
  double wx = 0, wy = 0, ix = 0, iy = 0;
  for (int i = 0; i < c.n; ++i) {
    wx += c.world_mm[static_cast<std::size_t>(i)].x;
    wy += c.world_mm[static_cast<std::size_t>(i)].y;
    ix += c.image_px[static_cast<std::size_t>(i)].x;
    iy += c.image_px[static_cast<std::size_t>(i)].y;
  }
  wx /= c.n, wy /= c.n, ix /= c.n, iy /= c.n;
  double ws = 0, is = 0;
  for (int i = 0; i < c.n; ++i) {
    ws += std::hypot(c.world_mm[static_cast<std::size_t>(i)].x - wx, c.world_mm[static_cast<std::size_t>(i)].y - wy);
    is += std::hypot(c.image_px[static_cast<std::size_t>(i)].x - ix, c.image_px[static_cast<std::size_t>(i)].y - iy);
  }
  ws = std::sqrt(2.0) * c.n / ws;
  is = std::sqrt(2.0) * c.n / is;
  Eigen::Matrix3d Tw, Ti;
  Tw << ws, 0, -ws * wx, 0, ws, -ws * wy, 0, 0, 1;
  Ti << is, 0, -is * ix, 0, is, -is * iy, 0, 0, 1;
  Eigen::Matrix<double, 9, 9> AtA = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i = 0; i < c.n; ++i) {
    const Eigen::Vector3d w = Tw * Eigen::Vector3d(c.world_mm[static_cast<std::size_t>(i)].x, c.world_mm[static_cast<std::size_t>(i)].y, 1);
    const Eigen::Vector3d p = Ti * Eigen::Vector3d(c.image_px[static_cast<std::size_t>(i)].x, c.image_px[static_cast<std::size_t>(i)].y, 1);
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << w.x(), w.y(), 1, 0, 0, 0, -p.x() * w.x(), -p.x() * w.y(), -p.x();
    r2 << 0, 0, 0, w.x(), w.y(), 1, -p.y() * w.x(), -p.y() * w.y(), -p.y();
    AtA += r1 * r1.transpose() + r2 * r2.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(AtA);
  const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d H = Ti.inverse() * Hn * Tw;
  if (std::abs(H(2, 2)) < 1e-15) return false;
  H /= H(2, 2);
  // Gauss-Newton refinement (the DLT minimises an algebraic error, not pixels).
  for (int it = 0; it < 5; ++it) {
    Eigen::Matrix<double, 8, 8> JtJ = Eigen::Matrix<double, 8, 8>::Zero();
    Eigen::Matrix<double, 8, 1> Jtr = Eigen::Matrix<double, 8, 1>::Zero();
    for (int i = 0; i < c.n; ++i) {
      const double X = c.world_mm[static_cast<std::size_t>(i)].x, Y = c.world_mm[static_cast<std::size_t>(i)].y;
      const double w = H(2, 0) * X + H(2, 1) * Y + 1;
      const double u = (H(0, 0) * X + H(0, 1) * Y + H(0, 2)) / w;
      const double v = (H(1, 0) * X + H(1, 1) * Y + H(1, 2)) / w;
      Eigen::Matrix<double, 8, 1> ju, jv;
      ju << X / w, Y / w, 1 / w, 0, 0, 0, -u * X / w, -u * Y / w;
      jv << 0, 0, 0, X / w, Y / w, 1 / w, -v * X / w, -v * Y / w;
      const double ru = u - c.image_px[static_cast<std::size_t>(i)].x, rv = v - c.image_px[static_cast<std::size_t>(i)].y;
      JtJ += ju * ju.transpose() + jv * jv.transpose();
      Jtr += ju * ru + jv * rv;
    }
    const Eigen::Matrix<double, 8, 1> dx = JtJ.ldlt().solve(Jtr);
    if (!dx.allFinite()) break;
    H(0, 0) -= dx(0), H(0, 1) -= dx(1), H(0, 2) -= dx(2);
    H(1, 0) -= dx(3), H(1, 1) -= dx(4), H(1, 2) -= dx(5);
    H(2, 0) -= dx(6), H(2, 1) -= dx(7);
  }
  if (!H.allFinite()) return false;
  m.kind = MapKind::Homography;
  m.H = H;
  m.params = 8;
  finish_stats(c, m);
  return true;
}

bool fit_pose(const Correspondences& c, const CameraIntrinsics& cam, bool full, PlaneMap& m) {
  m.cam = &cam;
  if (!full) {
    // Two landmarks cannot pin the plane's tilt (their corners span 80 mm across the baseline),
    // so the camera is taken as fronto-parallel: a similarity in the ideal image, and the depth
    // from the focal length and the scale.
    if (!fit_similarity(c, m)) return false;
    m.distance_mm = 0.5 * (cam.fx + cam.fy) / m.scale_px_per_mm;
    m.principal_px = {cam.cx, cam.cy};
    return true;
  }
  if (!fit_homography(c, m)) return false;
  Eigen::Matrix3d K;
  K << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  Eigen::Matrix3d B = K.inverse() * m.H;  // = lambda [r1 r2 t]
  const double lambda = 2.0 / (B.col(0).norm() + B.col(1).norm());
  B *= lambda;
  if (B(2, 2) < 0) B = -B;  // plane in front of the camera
  Eigen::Matrix3d Rr;
  Rr.col(0) = B.col(0);
  Rr.col(1) = B.col(1);
  Rr.col(2) = B.col(0).cross(B.col(1));
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Rr, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d Rn = svd.matrixU() * svd.matrixV().transpose();
  if (Rn.determinant() < 0) return false;
  m.R = Rn;
  m.t = B.col(2);
  m.kind = MapKind::Pose;
  return true;
}

}  // namespace cdpr::vision::detail
