// The whole configuration file of cdpr-servo: every layer's options (each layer owns its struct
// and the reader of its sections, e.g. vision/vision_options.hpp), gathered for the programs.
// YAML into plain structs, validated strictly: load_config() throws ConfigError with
// "file:line: key.path: reason"; programs print that one line and exit with status 2.
// Start-up code only (any thread, but not on a hot path).
#pragma once

#include <optional>
#include <string>

#include "cdpr/calib/calibration_options.hpp"
#include "cdpr/control/control_options.hpp"
#include "cdpr/control/motion_options.hpp"
#include "cdpr/control/servo_options.hpp"
#include "cdpr/core/yaml_reader.hpp"
#include "cdpr/io/board_options.hpp"
#include "cdpr/io/capture_options.hpp"
#include "cdpr/io/lcm_options.hpp"
#include "cdpr/robot/robot_options.hpp"
#include "cdpr/scan/scan_options.hpp"
#include "cdpr/sim/sim_options.hpp"
#include "cdpr/vision/vision_options.hpp"

namespace cdpr {

namespace control {
struct ControllerOptions;
}  // namespace control

struct Config {
  std::string source_file;       ///< the main config file, as given
  std::string calibration_file;  ///< resolved path, empty if none
  RobotConfig robot;    ///< after calibration_file's overrides
  DrivesConfig drives;  ///< after calibration_file's overrides
  /// robot:/drives: as the config file itself writes them, set only when a calibration_file
  /// overrode them. The simulator's hidden true robot is defined relative to these (its
  /// sim.true_geometry offsets), so loading a calibration never moves the simulated robot.
  std::optional<RobotConfig> robot_as_written;
  std::optional<DrivesConfig> drives_as_written;
  VisionConfig vision;
  CameraConfig camera;
  CalibrationConfig calibration;
  MotionConfig motion;
  BoardConfig board;
  ControlConfig control;
  SimConfig sim;
  ServoConfig servo;
  LcmConfig lcm;
  CaptureConfig capture;
  ScanConfig scan;
};

/// Loads and validates a config file (and the calibration file it points to).
Config load_config(const std::string& path);

/// Parses config text (tests); `name` stands for the file name in messages, `dir` for relative paths.
Config parse_config(const std::string& yaml_text, const std::string& name, const std::string& dir = ".");

/// The robot the simulator perturbs into its hidden truth: the config file's own robot:/drives:
/// (never the calibration's estimate of the truth).
const RobotConfig& sim_nominal_robot(const Config& cfg);
const DrivesConfig& sim_nominal_drives(const Config& cfg);

/// The sections of `cfg` the controller reads (control/controller.hpp).
control::ControllerOptions controller_options(const Config& cfg);

}  // namespace cdpr
