// What the landmark detector reports for one frame: every landmark's corners and centre in
// image pixels (OpenCV convention: origin at the centre of the top-left pixel, +x right, +y
// down) and the effector position in world millimetres (DESIGN.md frame) with a 1-sigma.
// Plain data, no OpenCV; a result is owned by its detector and reused frame after frame.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cdpr::vision {

struct Point2 {
  double x = 0;
  double y = 0;
};

/// Interleaved 8-bit BGR pixels (OpenCV's order): `data[y * stride + 3 * x + c]`.
/// `channels` must be 3; it is there so a wrong image is an error, not a misread.
struct BgrView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  int channels = 3;
};

struct LandmarkResult {
  std::string_view name;  ///< "effector" or the fixed landmark's config name (owned by the detector)
  double size_mm = 0;
  bool fixed = true;
  Point2 center_px;                  ///< projection of the square's centre (diagonals' intersection)
  std::array<Point2, 4> corners_px;  ///< top-left, top-right, bottom-right, bottom-left in the image
  double side_px = 0;                ///< mean side length in the image
  double measured_size_mm = 0;       ///< side length measured through the plane model
  double edge_sigma_px = 0;          ///< robust 1-sigma of the edge samples about the fitted lines
  // Fit quality, per side (top, right, bottom, left in the image): how many edge profiles each
  // side's line kept and the RMS of their edge points about it, for the excess-red fit and for
  // the luma refit merged into it (0 profiles: that side kept the excess-red line alone).
  std::array<int, 4> profiles_per_side{};
  std::array<double, 4> edge_rms_px{};
  std::array<int, 4> luma_profiles_per_side{};
};

struct EffectorResult {
  Point2 center_px;
  Point2 position_mm;  ///< world frame, in the effector landmark's plane
  Point2 sigma_mm;     ///< 1-sigma per axis
};

struct DetectionResult {
  bool ok = false;
  std::string error;            ///< one line; empty when ok
  std::string_view mode;        ///< measurement used: scale | similarity | homography | pose
  bool tracked = false;         ///< found by searching windows around the last positions
  /// detect_windows() only: tracking could not measure the frame from its windows; decode the
  /// whole frame and call detect() (nothing outside the windows was read).
  bool full_frame_needed = false;
  std::vector<LandmarkResult> landmarks;  ///< fixed landmarks first (config order), effector last
  bool has_effector = false;
  EffectorResult effector;
  double scale_px_per_mm = 0;   ///< image scale in the fixed landmarks' plane
};

}  // namespace cdpr::vision
