// The whole configuration of cdpr-servo: YAML into plain structs, validated strictly.
// load_config() throws ConfigError with "file:line: key.path: reason"; programs print that one
// line and exit with status 2. Start-up code only (any thread, but not on a hot path).
#pragma once

#include <string>

#include "cdpr/core/config_motion.hpp"
#include "cdpr/core/config_board.hpp"
#include "cdpr/core/config_sim.hpp"
#include "cdpr/core/config_calibration.hpp"
#include "cdpr/core/config_robot.hpp"
#include "cdpr/core/config_servo.hpp"
#include "cdpr/core/config_vision.hpp"
#include "cdpr/core/config_daemon.hpp"
#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

struct Config {
  std::string source_file;       ///< the main config file, as given
  std::string calibration_file;  ///< resolved path, empty if none
  RobotConfig robot;
  DrivesConfig drives;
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
};

/// Loads and validates a config file (and the calibration file it points to).
Config load_config(const std::string& path);

/// Parses config text (tests); `name` stands for the file name in messages, `dir` for relative paths.
Config parse_config(const std::string& yaml_text, const std::string& name, const std::string& dir = ".");

/// The directory part of a path ("." if none).
std::string directory_of(const std::string& path);

}  // namespace cdpr
