#include "calib_support.hpp"

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "cdpr/robot/workspace.hpp"

namespace cdpr::calib::test {

Config nominal_config() { return load_config(CDPR_SOURCE_DIR "/config/default.yaml"); }

TrueRobot make_true_robot(const Config& nominal, std::uint64_t seed, const Eigen::Vector2d& power_on_mm) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> off(-10.0, 10.0);
  std::uniform_int_distribution<int> sign(0, 1);
  RobotConfig robot = nominal.robot;
  DrivesConfig drives = nominal.drives;
  for (auto& a : robot.anchors_mm) a += Eigen::Vector2d(off(rng), off(rng));
  std::array<double, kCables> d{};
  for (int i = 0; i < kCables; ++i) d[i] = (*nominal.drives.effective_diameter_mm)[i] * (sign(rng) ? 1.02 : 0.98);
  drives.effective_diameter_mm = d;
  drives.length_at_zero_steps_mm.reset();
  RobotModel at_power_on = *RobotModel::create(robot, drives);
  std::array<double, kCables> l0{};
  const CableLengths l = at_power_on.lengths_mm(power_on_mm);
  for (int i = 0; i < kCables; ++i) l0[i] = l[i];
  drives.length_at_zero_steps_mm = l0;
  RobotModel model = *RobotModel::create(robot, drives);
  return TrueRobot{robot, drives, model};
}

std::array<Eigen::Vector2d, kCables> in_gauge(const std::array<Eigen::Vector2d, kCables>& a, double spacing_mm) {
  const Eigen::Vector2d d = a[1] - a[0];
  const Eigen::Rotation2Dd rot(-std::atan2(d.y(), d.x()));
  std::array<Eigen::Vector2d, kCables> out;
  for (int i = 0; i < kCables; ++i) out[i] = spacing_mm / d.norm() * (rot * (a[i] - a[0]));
  return out;
}

std::vector<Eigen::Vector2d> regular_grid(const RobotModel& model, int cols, int rows) {
  Eigen::Vector2d lo0 = model.robot().anchors_mm[0], hi0 = lo0;
  for (const auto& a : model.robot().anchors_mm) {
    lo0 = lo0.cwiseMin(a);
    hi0 = hi0.cwiseMax(a);
  }
  for (double inset = model.robot().workspace_margin_mm; inset < 400; inset += 5) {
    const Eigen::Vector2d lo = lo0.array() + inset, hi = hi0.array() - inset;
    std::vector<Eigen::Vector2d> out;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const Eigen::Vector2d q(lo.x() + (hi.x() - lo.x()) * c / (cols - 1), lo.y() + (hi.y() - lo.y()) * r / (rows - 1));
        if (check_pose_feasible(model, q).ok) out.push_back(q);
      }
    }
    if (static_cast<int>(out.size()) == cols * rows) return out;
  }
  return {};
}

}  // namespace cdpr::calib::test
