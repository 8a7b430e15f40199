// Calibration samples: motor steps at a pose and, when the camera saw the effector, its measured
// position. Read from the CSV of DESIGN.md:
//   steps_1,steps_2,steps_3,steps_4,x_mm,y_mm[,sigma_x_mm,sigma_y_mm][,cable_states]
// x_mm, y_mm empty where the camera did not see the effector; the optional sigma columns give
// the measurement's 1-sigma (mm) per row; the optional cable_states column one letter per cable
// (u unknown, t taut, s slack: "ttss" = hanging on cables 1 and 2). Edge code (CLI, tools); any thread.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib {

/// What is known about a cable at a sample: unknown (the model decides), taut (e.g. the robot
/// hangs on it), slack (deliberately paid out: its length says nothing, only the others count).
enum class CableState : std::uint8_t { unknown, taut, slack };

struct CalibrationSample {
  MotorSteps steps{};
  std::array<CableState, kCables> cable_state{};  ///< all unknown unless the recorder knew better
  std::optional<Eigen::Vector2d> camera_mm;        ///< measured effector position, world frame
  std::optional<Eigen::Vector2d> camera_sigma_mm;  ///< per-axis 1-sigma; nullopt = config default
};

/// Parses CSV text; `name` stands for the file in messages ("name:line: row R, column C: reason",
/// R the 0-based data row as in fit.rejected_rows).
Result<std::vector<CalibrationSample>> parse_samples_csv(const std::string& text, const std::string& name);
Result<std::vector<CalibrationSample>> read_samples_csv(const std::string& path);

/// Writes samples in the same layout (synthetic data, recordings).
std::string format_samples_csv(const std::vector<CalibrationSample>& samples);

}  // namespace cdpr::calib
