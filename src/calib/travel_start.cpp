// Steps-only start values (geometry_problem.hpp): zero lengths from the cable travels alone.
//
// With the configured anchors a_i, a pose q_k and cable i's length l0_i + t_ik (t from the steps),
// |q_k - a_i|^2 - |q_k - a_0|^2 = (l0_i + t_ik)^2 - (l0_0 + t_0k)^2 for every sample k and
// cable i > 0. The |q_k|^2 cancel, and with w_i = l0_i^2 - l0_0^2 treated as unknowns of their
// own the equations are linear in (q_k, w_i, l0_i):
//   -2 (a_i - a_0) . q_k - w_i - 2 t_ik l0_i + 2 t_0k l0_0 = t_ik^2 - t_0k^2 - |a_i|^2 + |a_0|^2.
// A common shift d of every pose is absorbed by the w_i (w_i - 2 (a_i - a_0) . d), so the poses
// are only known up to a translation; the zero lengths do not take part in that freedom and are
// determined. The first pose is pinned at the origin to remove it.
// One linear least-squares solve, no start needed: it is exact for the configured geometry and
// close for the true one, where a nonlinear fit started from the configured zero lengths (which
// can be hundreds of mm off when the counters were zeroed anywhere) falls into a collapsed
// solution (anchors on one point) or rejects every sample as an outlier.
#include <Eigen/QR>

#include "geometry_problem.hpp"

namespace cdpr::calib::detail {

std::optional<std::array<double, kCables>> zero_lengths_from_travel(
    const std::array<Eigen::Vector2d, kCables>& anchors, const std::vector<std::array<double, kCables>>& travel_mm) {
  const int n = static_cast<int>(travel_mm.size());
  // Unknowns: poses 1..n-1 (pose 0 pinned), w_1..w_3, l0_0..l0_3.
  const int unknowns = 2 * (n - 1) + (kCables - 1) + kCables;
  const int rows = (kCables - 1) * n;
  if (rows < unknowns + 4) return std::nullopt;  // too few samples to over-determine it
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(rows, unknowns);
  Eigen::VectorXd rhs(rows);
  const int w0 = 2 * (n - 1), l0 = w0 + kCables - 1;
  for (int k = 0; k < n; ++k) {
    const auto& t = travel_mm[static_cast<std::size_t>(k)];
    for (int i = 1; i < kCables; ++i) {
      const int r = (kCables - 1) * k + i - 1;
      const Eigen::Vector2d d = -2.0 * (anchors[i] - anchors[0]);
      if (k > 0) {
        m(r, 2 * (k - 1)) = d.x();
        m(r, 2 * (k - 1) + 1) = d.y();
      }
      m(r, w0 + i - 1) = -1.0;
      m(r, l0 + i) = -2.0 * t[i];
      m(r, l0) = 2.0 * t[0];
      rhs(r) = t[i] * t[i] - t[0] * t[0] - anchors[i].squaredNorm() + anchors[0].squaredNorm();
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(m);
  if (qr.rank() < unknowns) return std::nullopt;  // travels that do not pin the zero lengths
  const Eigen::VectorXd x = qr.solve(rhs);
  std::array<double, kCables> out{};
  for (int i = 0; i < kCables; ++i) {
    out[i] = x(l0 + i);
    if (!std::isfinite(out[i]) || out[i] <= 0) return std::nullopt;
  }
  return out;
}

}  // namespace cdpr::calib::detail
