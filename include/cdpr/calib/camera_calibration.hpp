// Camera intrinsics from chessboard photos, as OpenCV does it: findChessboardCorners, sub-pixel
// refinement, calibrateCamera; views of another size than most of them, views where the board is
// not found and views whose reprojection error is far off are reported (CameraView::note) and
// left out, so one odd image does not sink the set; an unreadable file is an error. Output in OpenCV's YAML layout (camera_matrix,
// distortion_coefficients, image_width, image_height, avg_reprojection_error, per-view errors),
// readable by cv::FileStorage. Pixels and millimetres. Edge code (reads files); any thread.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::calib {

struct CameraCalibrationOptions {
  int board_cols = 9;  ///< inner corners per row
  int board_rows = 6;  ///< inner corners per column
  double square_mm = 25.0;
  bool fix_aspect_ratio = false;  ///< fx = fy
  int distortion_coefficients = 5;  ///< 5 (k1 k2 p1 p2 k3) or 8 (rational model)
  /// A view whose RMS reprojection error exceeds this is left out and the rest recalibrated, px.
  double max_view_error_px = 1.0;
};

struct CameraView {
  std::string image;
  bool found = false;  ///< board detected
  bool used = false;   ///< in the final calibration
  double error_px = 0; ///< RMS reprojection error of this view (0 when not found)
  std::string note;    ///< why not used
};

struct CameraCalibration {
  int image_width = 0;
  int image_height = 0;
  std::array<double, 9> camera_matrix{};  ///< row-major 3x3
  std::vector<double> distortion;         ///< 5 or 8 coefficients, OpenCV order
  double avg_reprojection_error_px = 0;   ///< RMS over all used corners
  std::vector<CameraView> views;
  CameraCalibrationOptions options;
};

Result<CameraCalibration> calibrate_camera(const std::vector<std::string>& image_paths,
                                           const CameraCalibrationOptions& options);

/// The OpenCV YAML text (cv::FileStorage layout) of a camera calibration.
std::string format_camera_yaml(const CameraCalibration& c);

}  // namespace cdpr::calib
