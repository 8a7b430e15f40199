// The starting method, done the plain OpenCV way (measurement mode `scale`, and the baseline
// of bench/vision_detect_bench.cpp): excess red E = 0.701 R - 0.587 G - 0.114 B into an 8-bit
// (clipped) image, binarise at the threshold, erode, external contours, approxPolyDP to four
// corners with equal sides, classify by size, px/mm = top-edge length of the upper-left
// landmark / its size, effector = offset of its centre from the upper-left centre / px/mm.
// Allocates per call (that is the baseline). Any thread.
#pragma once

#include <vector>

#include "cdpr/vision/detection.hpp"
#include "cdpr/vision/vision_options.hpp"

namespace cdpr::vision {

/// A four-cornered square-ish blob of the starting method: corners in contour pixels.
struct ScaleSquare {
  std::array<Point2, 4> corners_px;  ///< TL, TR, BR, BL
  Point2 center_px;                  ///< mean of the corners
  double side_px = 0;
};

/// Step 1 of the starting method: the square blobs of a BGR frame.
std::vector<ScaleSquare> find_squares_scale(const BgrView& frame, const VisionConfig& cfg);

/// The whole starting method: squares, classification, scale, effector position. Fills `out`.
void detect_scale(const BgrView& frame, const VisionConfig& cfg, DetectionResult& out);

}  // namespace cdpr::vision
