#include "cdpr/robot/tensions.hpp"

#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <Eigen/QR>

namespace cdpr {

TensionResult distribute_tensions(const RobotModel& model, const Eigen::Vector2d& pose_mm,
                                  const Eigen::Vector2d& force_N) {
  TensionResult out;
  const double tmin = model.robot().tension_min_N;
  const double tmax = model.robot().tension_max_N;
  // Structure matrix: columns are the cable directions acting on the platform (= -gradient).
  Eigen::Matrix<double, 2, kCables> a = -model.jacobian(pose_mm).transpose();
  if (!a.allFinite() || !pose_mm.allFinite() || !force_N.allFinite()) {
    out.reason = "invalid pose or force";
    return out;
  }
  const Eigen::Vector2d w = -force_N;
  // A = Q R (of A^T): the last two columns of Q span the null space of A.
  Eigen::HouseholderQR<Eigen::Matrix<double, 4, 2>> qr(a.transpose());
  const Eigen::Matrix4d q = qr.householderQ();
  const Eigen::Matrix2d r = qr.matrixQR().topLeftCorner<2, 2>().triangularView<Eigen::Upper>();
  if (std::abs(r(0, 0)) < 1e-9 || std::abs(r(1, 1)) < 1e-9) {
    out.reason = "cables are parallel: the platform is not constrained";
    return out;
  }
  // Minimum-norm particular solution t_p = Q1 R^-T w.
  const Eigen::Matrix<double, 4, 2> q1 = q.leftCols<2>();
  const Eigen::Matrix<double, 4, 2> n = q.rightCols<2>();
  const Eigen::Vector4d tp = q1 * r.transpose().triangularView<Eigen::Lower>().solve(w);
  const Eigen::Vector4d mid = Eigen::Vector4d::Constant(0.5 * (tmin + tmax));

  // Feasible set in null-space coordinates lambda: tmin <= tp + N lambda <= tmax, eight lines
  // c_k . lambda <= b_k.
  Eigen::Matrix<double, 8, 2> c;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < kCables; ++i) {
    c.row(i) = n.row(i);
    b[i] = tmax - tp[i];
    c.row(i + 4) = -n.row(i);
    b[i + 4] = tp[i] - tmin;
  }
  const double tol = 1e-9 * (1.0 + tmax);
  auto feasible = [&](const Eigen::Vector2d& l) { return ((c * l - b).array() <= tol).all(); };
  // N has orthonormal columns, so |tp + N l - mid|^2 = |N^T (tp - mid) + l|^2 + const.
  const Eigen::Vector2d l0 = -n.transpose() * (tp - mid);
  auto cost = [&](const Eigen::Vector2d& l) { return (l - l0).squaredNorm(); };

  Eigen::Vector2d best = l0;
  double best_cost = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector2d& l) {
    if (l.allFinite() && feasible(l) && cost(l) < best_cost) {
      best = l;
      best_cost = cost(l);
    }
  };
  consider(l0);
  if (!std::isfinite(best_cost)) {
    for (int k = 0; k < 8; ++k) {
      const double cn = c.row(k).squaredNorm();
      if (cn < 1e-18) continue;
      // Projection of l0 onto the line c_k . l = b_k.
      consider(l0 - c.row(k).transpose() * ((c.row(k).dot(l0) - b[k]) / cn));
      for (int m = k + 1; m < 8; ++m) {
        Eigen::Matrix2d s;
        s.row(0) = c.row(k);
        s.row(1) = c.row(m);
        if (std::abs(s.determinant()) < 1e-12) continue;
        consider(s.partialPivLu().solve(Eigen::Vector2d(b[k], b[m])));
      }
    }
  }
  if (!std::isfinite(best_cost)) {
    out.reason = "no cable tensions within [" + std::to_string(tmin) + ", " + std::to_string(tmax) +
                 "] N hold the platform here";
    return out;
  }
  out.feasible = true;
  out.tensions_N = (tp + n * best).cwiseMax(tmin).cwiseMin(tmax);
  return out;
}

}  // namespace cdpr
