// Calibration samples: motor steps at a pose and, when the camera saw the effector, its measured
// position. Read from the CSV of DESIGN.md:
//   steps_1,steps_2,steps_3,steps_4,x_mm,y_mm[,sigma_x_mm,sigma_y_mm]
// x_mm, y_mm empty where the camera did not see the effector; the optional sigma columns give
// the measurement's 1-sigma (mm) per row. Edge code (CLI, tools); any thread.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib {

struct CalibrationSample {
  MotorSteps steps{};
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
