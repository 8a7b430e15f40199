// The image-to-laser-plane homography from a chessboard laid in the light plane, found without
// clicking (OpenCV's findChessboardCornersSB, sub-pixel), with the lens distortion of a camera
// file from `cdpr calibrate camera` removed first when one is given. The plane frame is the
// board's: inner corner (0, 0) at the origin, x along the board's columns pointing right in the
// image, y along its rows pointing up in the image (so z points toward the camera). Text in,
// text out; the caller does the file I/O. Any thread.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::scan {

/// A camera's pinhole and distortion (OpenCV's k1 k2 p1 p2 k3 k4 k5 k6).
struct Lens {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> dist;
  int width = 0, height = 0;
};

/// Reads `camera_matrix`, `distortion_coefficients`, `image_width`, `image_height` of a camera
/// YAML as `cdpr calibrate camera` writes it.
Result<Lens> parse_camera_yaml(const std::string& text);

struct BoardSpec {
  int cols = 13;  ///< inner corners along a row
  int rows = 9;
  double square_mm = 2.5;
};

struct PlaneCalibration {
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();  ///< undistorted px -> plane mm
  std::optional<Lens> lens;
  BoardSpec board;
  int image_width = 0, image_height = 0;
  int corners = 0;
  double rms_px = 0;   ///< corners against the board mapped into the image
  double rms_mm = 0;   ///< corners mapped into the plane against the board
  double max_mm = 0;

  /// Image pixels (distorted, as taken) -> plane mm.
  std::vector<Eigen::Vector2d> to_plane(const std::vector<Eigen::Vector2d>& px) const;
};

/// Finds the board and fits the homography; errors: board not found, image size not the lens's.
Result<PlaneCalibration> calibrate_plane(const PlaneView& image, const BoardSpec& board, const std::optional<Lens>& lens);

std::string format_plane_yaml(const PlaneCalibration& c);
Result<PlaneCalibration> parse_plane_yaml(const std::string& text);

}  // namespace cdpr::scan
