// Shared by the calib tests: the nominal robot of config/default.yaml and a seeded "true" robot
// that differs from it as a real one would (anchors off by up to 10 mm, drums 2 % off, unknown
// zero lengths).
#pragma once

#include <cstdint>
#include <vector>

#include "cdpr/config/config.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib::test {

Config nominal_config();

struct TrueRobot {
  RobotConfig robot;
  DrivesConfig drives;
  RobotModel model;
};

/// Nominal geometry perturbed with a seeded generator; zero lengths = true lengths at `power_on_mm`.
TrueRobot make_true_robot(const Config& nominal, std::uint64_t seed, const Eigen::Vector2d& power_on_mm);

/// The true anchors aligned to the steps-only gauge: anchor 1 at the origin, anchor 2 on +x at
/// the configured spacing (a similarity: steps alone cannot see position, rotation or size).
std::array<Eigen::Vector2d, kCables> in_gauge(const std::array<Eigen::Vector2d, kCables>& anchors, double spacing_mm);

/// The largest regular cols x rows grid, centred in the anchor box, whose every pose is feasible.
std::vector<Eigen::Vector2d> regular_grid(const RobotModel& model, int cols, int rows);

}  // namespace cdpr::calib::test
