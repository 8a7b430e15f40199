#include "cdpr/config/config.hpp"

#include "cdpr/control/controller.hpp"
#include "cdpr/core/atomic_file.hpp"

namespace cdpr {

control::ControllerOptions controller_options(const Config& cfg) {
  return control::ControllerOptions{cfg.motion, cfg.servo, cfg.control, cfg.calibration};
}

const RobotConfig& sim_nominal_robot(const Config& cfg) { return cfg.robot_as_written ? *cfg.robot_as_written : cfg.robot; }

const DrivesConfig& sim_nominal_drives(const Config& cfg) {
  return cfg.drives_as_written ? *cfg.drives_as_written : cfg.drives;
}

namespace {

std::string resolve(const std::string& dir, const std::string& p) {
  if (p.empty() || p.front() == '/') return p;
  return dir + "/" + p;
}

// A calibration file overrides only the robot/drives values it holds (DESIGN.md, issue 4).
void apply_calibration_file(Config& cfg, const std::string& path) {
  YamlMap top(load_yaml_file(path), path, "");
  if (auto robot = top.map("robot")) parse_robot_section(*robot, cfg.robot, false);
  if (auto drives = top.map("drives")) parse_drives_section(*drives, cfg.drives);
  // sigma: and fit: describe the estimate; the robot model does not use them.
  top.raw("sigma");
  top.raw("fit");
  top.finish();
}

Config parse_root(const YAML::Node& root, const std::string& name, const std::string& dir) {
  Config cfg;
  cfg.source_file = name;
  YamlMap top(root, name, "");
  auto robot = top.map("robot");
  if (!robot) top.fail("robot", "required section is missing");
  parse_robot_section(*robot, cfg.robot, true);
  if (auto drives = top.map("drives")) parse_drives_section(*drives, cfg.drives);
  if (auto vision = top.map("vision")) parse_vision_section(*vision, cfg.vision);
  if (auto camera = top.map("camera")) parse_camera_section(*camera, cfg.camera, dir);
  if (auto calibration = top.map("calibration")) parse_calibration_section(*calibration, cfg.calibration);
  if (auto motion = top.map("motion")) parse_motion_section(*motion, cfg.motion);
  if (auto board = top.map("board")) parse_board_section(*board, cfg.board);
  if (auto control = top.map("control")) parse_control_section(*control, cfg.control);
  if (auto sim = top.map("sim")) parse_sim_section(*sim, cfg.sim);
  if (auto servo = top.map("servo")) parse_servo_section(*servo, cfg.servo);
  if (auto lcm = top.map("lcm")) parse_lcm_section(*lcm, cfg.lcm);
  if (auto capture = top.map("capture")) parse_capture_section(*capture, cfg.capture, dir);
  if (auto scan = top.map("scan")) parse_scan_section(*scan, cfg.scan, dir);
  std::string calib;
  top.read("calibration_file", calib);
  top.finish();
  if (!calib.empty()) {
    RobotConfig robot_written = cfg.robot;
    DrivesConfig drives_written = cfg.drives;
    finalize_robot_config(robot_written, drives_written, name);
    cfg.robot_as_written = robot_written;
    cfg.drives_as_written = drives_written;
    cfg.calibration_file = resolve(dir, calib);
    apply_calibration_file(cfg, cfg.calibration_file);
  }
  finalize_robot_config(cfg.robot, cfg.drives, name);
  return cfg;
}

}  // namespace

Config load_config(const std::string& path) { return parse_root(load_yaml_file(path), path, directory_of(path)); }

Config parse_config(const std::string& yaml_text, const std::string& name, const std::string& dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  return parse_root(root, name, dir);
}

}  // namespace cdpr
