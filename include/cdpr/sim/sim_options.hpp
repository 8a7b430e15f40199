// The `sim:` config section: the simulated grbl board (sim/grbl_sim.hpp) and the simulated
// robot's hidden true geometry (sim/sim_robot.hpp), which may differ from the nominal
// robot:/drives: sections on purpose so that calibration has something to find, and the simulated
// camera (sim/sim_camera.hpp, runtime/sim_camera_source.hpp) that films the true pose. Start-up only.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/robot/cable_count.hpp"

namespace cdpr {

class YamlMap;

struct SimBoardConfig {
  bool classic = false;  ///< true: "Grbl 1.1h" (128-byte RX, 15 blocks, no sticky error); false: grblHAL
  int rx_buffer_bytes = 0;  ///< RX buffer size reported in [OPT:] (usable = size - 1); 0 = 128 classic / 1024
  int planner_blocks = 0;   ///< planner size; 0 = 15 classic / 35 grblHAL
  /// true: the board starts with $100-$133 matching robot:/drives:/board: (as after `cdpr board
  /// settings --write`); false: grbl factory defaults (250 steps/mm).
  bool preload_settings = true;
  /// Probability per reply line that the board also sends a line of garbage bytes (noisy cable test).
  double garbage_line_rate = 0.0;
};

struct SimTrueGeometry {
  /// Added to robot.anchors_mm, mm.
  std::array<Eigen::Vector2d, kCables> anchor_offsets_mm{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                                   Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  /// True winding diameters, mm; all 0 = the nominal ones.
  std::array<double, kCables> effective_diameter_mm{0, 0, 0, 0};
  /// Added to the nominal cable lengths at motor position 0, mm.
  std::array<double, kCables> zero_length_error_mm{0, 0, 0, 0};
  /// Cable stiffness for the slack/stretch model, N/mm.
  double cable_stiffness_N_per_mm = 500.0;
};

/// The simulated webcam: renders the true effector pose as a 1080p MJPEG frame.
struct SimCameraConfig {
  /// Camera, placement and optics of one recorded frame-set category (sim/scene_frameset.hpp):
  /// clean | noisy | distortion | tilt | distractors | dim | parallax. The robot itself (pulleys,
  /// landmarks, effector size) always comes from this config.
  std::string scene = "clean";
  int jpeg_quality = 85;    ///< [1, 100]
  double rate_hz = 15.0;    ///< frame rate, Hz, (0, 1000]
  double latency_s = 0.0;   ///< extra delay between exposure and delivery, s, [0, 10]
};

/// A change of the hidden true robot while the simulator runs (what the drift monitor must find):
/// creep (a zero length growing linearly over duration_s), slip (a zero length jumping), drum
/// (a winding diameter changing by a percentage: the cable wound onto another layer), anchor (a
/// pulley moving by (x, y) mm).
struct SimFault {
  /// camera: the simulated camera turns (pan and tilt) so the image moves by amount px; the
  /// robot's geometry stays (only the renderer changes).
  enum class Kind { creep, slip, drum, anchor, camera };
  Kind kind = Kind::slip;
  int index = 0;                 ///< the cable (creep, slip, drum) or the anchor (0-3); camera: unused
  double at_s = 0;               ///< when it starts, seconds after the simulator started
  double duration_s = 0;         ///< creep: reaches its amount this long after at_s
  Eigen::Vector2d amount{0, 0};  ///< mm (creep, slip: x), % (drum: x), mm (anchor: x, y), px (camera: x, y)
};

struct SimConfig {
  std::uint64_t seed = 1;
  SimBoardConfig board;
  SimTrueGeometry true_geometry;
  SimCameraConfig camera;
  std::vector<SimFault> faults;
};

/// The scene names sim.camera.scene accepts (the frame-set categories), in order.
const std::array<const char*, 7>& sim_camera_scenes();

void parse_sim_section(YamlMap& m, SimConfig& out);

}  // namespace cdpr
