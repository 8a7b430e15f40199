// The `vision:` and `camera:` config sections (landmark detection and measurement).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace cdpr {

class YamlMap;

/// A red square fixed to the frame (pulley landmark), centred at center_mm in the world frame.
struct FixedLandmarkConfig {
  std::string name;
  double size_mm = 80.0;
  Eigen::Vector2d center_mm = Eigen::Vector2d::Zero();
};

struct VisionConfig {
  int excess_red_threshold = 38;
  /// scale | similarity | homography | pose | auto
  std::string measurement = "auto";
  double effector_size_mm = 111.0;
  /// z of the effector landmark plane relative to the fixed landmarks; negative = toward the camera.
  double effector_plane_offset_mm = 0.0;
  std::vector<FixedLandmarkConfig> fixed_landmarks{
      {"pulley_ul", 80.0, Eigen::Vector2d(0, 0)}, {"pulley_ur", 80.0, Eigen::Vector2d(940, 0)}};
  /// Side length limits of a landmark in the image, full-resolution px.
  double min_landmark_px = 20.0;
  double max_landmark_px = 400.0;
  /// A blob is a square when its longest / shortest side is at most 1 + square_tolerance.
  double square_tolerance = 0.2;
  /// Erosion (3x3 iterations) of the binarised image in mode `scale` (the starting method).
  int erode_iterations = 1;
  /// Half width of the window, centred on each edge, whose area locates it, px (should cover
  /// most of the blur; larger takes in more noise and texture).
  double edge_window_px = 2.0;
  /// After the excess-red edges, also locate every side on the full-resolution luma (either
  /// sign of step) and merge both by their variances: JPEG 4:2:0 chroma alone is coarse.
  bool refine_luma = true;
  /// Track landmarks in windows around their last positions; full frame when one is lost.
  bool tracking = true;
  /// Margin added around a landmark's last bounding box to form its search window, px.
  double tracking_margin_px = 40.0;
  /// Tracking: the fixed landmarks' last full fit is kept and checked cheaply per frame; it is
  /// refitted when the check sees a corner move by more than fixed_moved_px (camera bumped), px,
  /// and at least every fixed_refit_frames frames (1 = every frame, no keeping).
  double fixed_moved_px = 0.25;
  int fixed_refit_frames = 30;
};

struct CameraConfig {
  /// OpenCV YAML with camera_matrix, distortion_coefficients; resolved relative to the config file.
  std::string intrinsics_file;
};

void parse_vision_section(YamlMap& m, VisionConfig& out);
void parse_camera_section(YamlMap& m, CameraConfig& out, const std::string& config_dir);

}  // namespace cdpr
