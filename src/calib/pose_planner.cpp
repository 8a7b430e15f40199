#include "cdpr/calib/pose_planner.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <fmt/format.h>
#include <limits>

#include <ceres/jet.h>
#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "cdpr/calib/cable_model.hpp"
#include "cdpr/core/units.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::calib {

namespace {

constexpr int kGeometry = 16;  // 8 anchor coordinates, 4 zero lengths, 4 diameters (+ radius)

// Jacobian rows of one sample: 4 cable rows (+ 2 camera rows), columns: geometry then pose.
Eigen::MatrixXd sample_jacobian(const RobotModel& model, const CalibrationConfig& cal, const Eigen::Vector2d& q,
                                bool steps_only) {
  const bool fit_r = cal.fit_pulley_radius;
  const int g = kGeometry + (fit_r ? 1 : 0);
  const int rows = kCables + (steps_only ? 0 : 2);
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(rows, g + 2);
  using Jet = ceres::Jet<double, 5>;  // anchor x, y, radius, pose x, y
  const RobotConfig& r = model.robot();
  const DrivesConfig& d = model.drives();
  const CableLengths l = model.lengths_mm(q);
  for (int i = 0; i < kCables; ++i) {
    const double a = deg_to_rad(r.pulley_inlet_deg[i]);
    const Jet len = cable_length_mm(Jet(r.anchors_mm[i].x(), 0), Jet(r.anchors_mm[i].y(), 1),
                                    Jet(r.pulley_radius_mm, 2), std::cos(a), std::sin(a),
                                    Jet(q.x(), 3) + r.platform_offsets_mm[i].x(),
                                    Jet(q.y(), 4) + r.platform_offsets_mm[i].y());
    const double inv_sigma = 1.0 / cal.cable_sigma_mm;
    j(i, 2 * i) = len.v[0] * inv_sigma;
    j(i, 2 * i + 1) = len.v[1] * inv_sigma;
    j(i, 8 + i) = -inv_sigma;
    // d/dD of -(L0 + dir * steps * pi * D / C) = -(L - L0) / D at the pose's own steps.
    j(i, 12 + i) = -(l[i] - model.length_at_zero_steps_mm()[i]) / (*d.effective_diameter_mm)[i] * inv_sigma;
    if (fit_r) j(i, 16) = len.v[2] * inv_sigma;
    j(i, g) = len.v[3] * inv_sigma;
    j(i, g + 1) = len.v[4] * inv_sigma;
  }
  if (!steps_only) {
    j(kCables, g) = 1.0 / cal.camera_sigma_mm;
    j(kCables + 1, g + 1) = 1.0 / cal.camera_sigma_mm;
  }
  return j;
}

Eigen::MatrixXd sample_information(const RobotModel& model, const CalibrationConfig& cal, const Eigen::Vector2d& q,
                                   bool steps_only) {
  const Eigen::MatrixXd j = sample_jacobian(model, cal, q, steps_only);
  const Eigen::Index g = j.cols() - 2;
  const Eigen::MatrixXd jg = j.leftCols(g);
  const Eigen::MatrixXd jp = j.rightCols(2);
  const Eigen::Matrix2d pp = jp.transpose() * jp;
  const Eigen::MatrixXd gp = jg.transpose() * jp;
  Eigen::MatrixXd info = jg.transpose() * jg - gp * pp.inverse() * gp.transpose();
  if (steps_only) {
    // Gauge: anchor 1 and anchor 2 are fixed, their four columns leave the problem.
    return info.bottomRightCorner(g - 4, g - 4);
  }
  return info;
}

double log_det(const Eigen::MatrixXd& m) {
  const Eigen::LLT<Eigen::MatrixXd> llt(m);
  if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

}  // namespace

Eigen::MatrixXd geometry_information(const RobotModel& model, const CalibrationConfig& cal,
                                     const std::vector<Eigen::Vector2d>& poses_mm, bool steps_only) {
  Eigen::MatrixXd info;
  for (const auto& q : poses_mm) {
    const Eigen::MatrixXd s = sample_information(model, cal, q, steps_only);
    if (info.size() == 0) info = Eigen::MatrixXd::Zero(s.rows(), s.cols());
    info += s;
  }
  return info;
}

std::vector<double> predicted_sigmas(const RobotModel& model, const CalibrationConfig& cal,
                                     const std::vector<Eigen::Vector2d>& poses_mm, bool steps_only) {
  const Eigen::MatrixXd info = geometry_information(model, cal, poses_mm, steps_only);
  if (info.size() == 0) return {};
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(info);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(info);
  const auto& sv = svd.singularValues();
  if (sv[sv.size() - 1] < 1e-12 * sv[0]) return {};
  const Eigen::MatrixXd cov = ldlt.solve(Eigen::MatrixXd::Identity(info.rows(), info.cols()));
  std::vector<double> out;
  for (Eigen::Index k = 0; k < cov.rows(); ++k) out.push_back(std::sqrt(std::max(0.0, cov(k, k))));
  return out;
}

namespace {

struct Box {
  Eigen::Vector2d lo, hi;
};

// The anchors' bounding box: the workspace lies inside it.
Box anchor_box(const RobotModel& model) {
  Box b{model.robot().anchors_mm[0], model.robot().anchors_mm[0]};
  for (const auto& a : model.robot().anchors_mm) {
    b.lo = b.lo.cwiseMin(a);
    b.hi = b.hi.cwiseMax(a);
  }
  return b;
}

// Feasible with room around it: a pose on the very edge of the workspace (a cable at its length
// limit, the margin) is refused as a path's start once re-expressed in a slightly different
// model, or after the hanging states of a calibration.
bool feasible_with_room(const RobotModel& model, const Eigen::Vector2d& q) {
  constexpr double kRoom_mm = 2.0;
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(0, 0), Eigen::Vector2d(kRoom_mm, 0), Eigen::Vector2d(-kRoom_mm, 0),
                                  Eigen::Vector2d(0, kRoom_mm), Eigen::Vector2d(0, -kRoom_mm)}) {
    if (!check_pose_feasible(model, q + d).ok) return false;
  }
  return true;
}

// The calibration grid: grid_mm steps centred in the anchors' box (symmetric candidates on a
// symmetric robot).
struct Grid {
  Eigen::Vector2d start;
  int nx = 0, ny = 0;
};

Grid calibration_grid(const Box& b, double grid_mm) {
  Grid g;
  g.nx = static_cast<int>(std::floor((b.hi.x() - b.lo.x()) / grid_mm));
  g.ny = static_cast<int>(std::floor((b.hi.y() - b.lo.y()) / grid_mm));
  g.start = b.lo + 0.5 * ((b.hi - b.lo) - grid_mm * Eigen::Vector2d(g.nx, g.ny));
  return g;
}

}  // namespace

std::vector<Eigen::Vector2d> candidate_poses(const RobotModel& model, double grid_mm) {
  const Grid g = calibration_grid(anchor_box(model), grid_mm);
  std::vector<Eigen::Vector2d> out;
  for (int iy = 0; iy <= g.ny; ++iy) {
    for (int ix = 0; ix <= g.nx; ++ix) {
      const Eigen::Vector2d q = g.start + grid_mm * Eigen::Vector2d(ix, iy);
      if (feasible_with_room(model, q)) out.push_back(q);
    }
  }
  return out;
}

Result<std::vector<Eigen::Vector2d>> plan_verification_poses(const RobotModel& model, const CalibrationConfig& cal,
                                                             int count, unsigned seed, const Eigen::Vector2d& from) {
  if (count < 1) return fail("the number of poses must be at least 1");
  const Box b = anchor_box(model);
  const double grid_mm = cal.plan_grid_mm;
  const Grid g = calibration_grid(b, grid_mm);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(b.lo.x(), b.hi.x()), uy(b.lo.y(), b.hi.y());
  std::vector<Eigen::Vector2d> out;
  // The workspace covers a good part of the anchors' box: a thousand draws per pose is far more
  // than any robot the configuration check accepts needs; a failure says so instead of looping.
  for (long tries = 0; static_cast<int>(out.size()) < count && tries < 1000L * count; ++tries) {
    const Eigen::Vector2d q(ux(rng), uy(rng));
    const Eigen::Vector2d cell = (q - g.start) / grid_mm;
    const Eigen::Vector2d nearest = g.start + grid_mm * Eigen::Vector2d(std::round(cell.x()), std::round(cell.y()));
    if ((q - nearest).norm() < 0.25 * grid_mm || !feasible_with_room(model, q)) continue;
    out.push_back(q);
  }
  if (static_cast<int>(out.size()) < count) {
    return fail(fmt::format("only {} of {} verification poses found in the workspace", out.size(), count));
  }
  return order_for_travel(std::move(out), from, from);
}

Result<std::vector<Eigen::Vector2d>> plan_calibration_poses(const RobotModel& model, const CalibrationConfig& cal,
                                                            int count, bool steps_only) {
  if (count < 1) return fail("the number of poses must be at least 1");
  const std::vector<Eigen::Vector2d> cand = candidate_poses(model, cal.plan_grid_mm);
  if (static_cast<int>(cand.size()) < count) {
    return fail(fmt::format("only {} feasible candidate poses on a {} mm grid for {} poses (lower "
                            "calibration.plan_grid_mm)",
                            cand.size(), cal.plan_grid_mm, count));
  }
  std::vector<Eigen::MatrixXd> infos;
  infos.reserve(cand.size());
  for (const auto& q : cand) infos.push_back(sample_information(model, cal, q, steps_only));
  const Eigen::Index g = infos.front().rows();
  // A tiny prior keeps log det finite until enough poses are chosen; scaled per parameter so the
  // choice stays (almost) independent of the parameters' units, as D-optimality is.
  Eigen::VectorXd mean_diag = Eigen::VectorXd::Zero(g);
  for (const auto& m : infos) mean_diag += m.diagonal();
  mean_diag /= static_cast<double>(infos.size());
  Eigen::MatrixXd total = Eigen::MatrixXd(1e-6 * mean_diag.cwiseMax(1e-300).asDiagonal());
  std::vector<bool> used(cand.size(), false);
  std::vector<Eigen::Vector2d> out;
  for (int n = 0; n < count; ++n) {
    double best = -std::numeric_limits<double>::infinity();
    std::size_t best_k = cand.size();
    for (std::size_t k = 0; k < cand.size(); ++k) {
      if (used[k]) continue;
      const double v = log_det(total + infos[k]);
      if (v > best) {
        best = v;
        best_k = k;
      }
    }
    if (best_k == cand.size()) return fail("pose planning failed: the information matrix is singular");
    used[best_k] = true;
    total += infos[best_k];
    out.push_back(cand[best_k]);
  }
  return out;
}

double travel_mm(const Eigen::Vector2d& from, const std::vector<Eigen::Vector2d>& poses, const Eigen::Vector2d& to) {
  double d = 0;
  Eigen::Vector2d at = from;
  for (const auto& p : poses) {
    d += (p - at).norm();
    at = p;
  }
  return d + (to - at).norm();
}

std::vector<Eigen::Vector2d> order_for_travel(std::vector<Eigen::Vector2d> poses, const Eigen::Vector2d& from,
                                              const Eigen::Vector2d& to) {
  Eigen::Vector2d at = from;
  for (std::size_t i = 0; i < poses.size(); ++i) {  // nearest neighbour
    std::size_t best = i;
    for (std::size_t j = i + 1; j < poses.size(); ++j) {
      if ((poses[j] - at).squaredNorm() < (poses[best] - at).squaredNorm()) best = j;
    }
    std::swap(poses[i], poses[best]);
    at = poses[i];
  }
  // 2-opt on the open tour with fixed ends: stop k of the tour is `from` (k = 0), pose k - 1,
  // or `to` (k = n + 1); reversing poses i..j replaces edges (i-1, i) and (j, j+1).
  const std::size_t n = poses.size();
  const auto stop = [&](std::size_t k) -> const Eigen::Vector2d& { return k == 0 ? from : k > n ? to : poses[k - 1]; };
  for (bool improved = true; improved;) {
    improved = false;
    for (std::size_t i = 1; i + 1 <= n; ++i) {
      for (std::size_t j = i + 1; j <= n; ++j) {
        const double before = (stop(i) - stop(i - 1)).norm() + (stop(j + 1) - stop(j)).norm();
        const double after = (stop(j) - stop(i - 1)).norm() + (stop(j + 1) - stop(i)).norm();
        if (after < before - 1e-9) {
          std::reverse(poses.begin() + static_cast<std::ptrdiff_t>(i - 1), poses.begin() + static_cast<std::ptrdiff_t>(j));
          improved = true;
        }
      }
    }
  }
  return poses;
}

}  // namespace cdpr::calib
