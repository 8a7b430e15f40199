// The `scan:` config section: the profile scan on the robot (`cdpr ctl scan`): the rotary axis
// that turns the object, the head camera's frame source, where the head sits on the effector and
// where the object's axis lies in the robot frame. Start-up code only.
#pragma once

#include <string>

#include <Eigen/Core>

namespace cdpr {

class YamlMap;

struct ScanConfig {
  /// The grbl axis letter of the rotary axis that turns the object about its axis (B, C, U, V or
  /// W: X Y Z A drive the cables), its position in degrees.
  char rotary_axis = 'B';
  /// The head camera: "sim" (rendered at the simulator's true pose, board.port: sim), a V4L2
  /// device (a path under /dev/), or a folder of images taken one per view in name order.
  std::string capture = "sim";
  double rotary_feed_deg_min = 7200;  ///< rotary moves' feed, deg/min
  double settle_s = 0.3;              ///< wait after the rotary axis stopped, before the grab, s
  /// Camera frames of the effector averaged per section (at rest) for its measured offset.
  int offset_frames = 5;
  double speed_mm_s = 20;             ///< the gotos between sections, mm/s
  /// Robot frame (mm): where the object's axis is at section offset 0, and its direction (unit
  /// after reading). The object's axis lies in the robot's plane.
  Eigen::Vector2d axis_point_mm{420, 450};
  Eigen::Vector2d axis_direction{1, 0};
  /// The head's mounting: where its laser plane crosses the object's axis line, relative to the
  /// effector point (robot frame, mm). The laser plane is perpendicular to the axis.
  Eigen::Vector2d head_offset_mm{50, 0};
  /// The direction in the laser plane (the plane calibration's frame, unit after reading) the
  /// head's plane moves when the effector moves left of the axis direction: the object's axis
  /// then appears displaced the other way, and a scan's PLAN.csv says by how much per image
  /// (shift_x_mm, shift_y_mm from the camera-measured distance off the axis line).
  Eigen::Vector2d lateral_in_plane{1, 0};
  /// capture sim: the solid turned on the rotary axis (cylinder or connector, sim/scan_render.hpp).
  std::string sim_solid = "connector";
  /// capture sim: where the object's axis crosses the head's laser plane (plane frame, mm) with
  /// the head on the axis line (`cdpr sim render-scan --axis` has the same default).
  Eigen::Vector2d sim_axis_mm{0.4, -0.3};

  /// The section offset (mm along the axis) the head is at when the effector is at `pose_mm`.
  double offset_at(const Eigen::Vector2d& pose_mm) const;
  /// How far the head's plane crossing is off the axis line (mm, left of the direction), at `pose_mm`.
  double lateral_at(const Eigen::Vector2d& pose_mm) const;
  /// The effector pose that puts the head at section offset `offset_mm` on the axis line.
  Eigen::Vector2d pose_for(double offset_mm) const;
};

/// `dir`: the config file's folder; a capture folder is relative to it and must exist.
void parse_scan_section(YamlMap& m, ScanConfig& out, const std::string& dir);

}  // namespace cdpr
