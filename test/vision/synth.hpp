// Test support: frames drawn here, independent of the sim renderer — squares with exact area
// coverage (supersampled only near their edges), distractors, cables, blur and seeded noise;
// BGR -> full-range BT.601 YCbCr 4:2:0 planes as a JPEG encoder would subsample them.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cdpr/core/image.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision::test {

using Quad = std::array<Point2, 4>;

/// A square of side `side_px` centred at c, turned by angle_rad (TL, TR, BR, BL).
Quad square(Point2 c, double side_px, double angle_rad = 0);

/// Paints `q` (convex, TL..BR order) with colour (b, g, r) over `img` (CV_64FC3) by coverage.
void paint_quad(cv::Mat& img, const Quad& q, cv::Scalar bgr);
/// A filled disk by coverage.
void paint_disk(cv::Mat& img, Point2 c, double r, cv::Scalar bgr);
/// A straight dark line (cable) of the given width across the image.
void paint_line(cv::Mat& img, Point2 a, Point2 b, double width_px, cv::Scalar bgr);

/// Green background (b, g, r) of the given size, CV_64FC3.
cv::Mat background(int w, int h, cv::Scalar bgr = {58, 132, 68});
/// Blur (sigma px, 0 = none), noise (sigma DN, seeded) and rounding to CV_8UC3.
cv::Mat finish(const cv::Mat& img, double blur_sigma, double noise_sigma, std::uint64_t seed);

BgrView bgr_view(const cv::Mat& bgr8);

/// Owned full-range YCbCr planes with 4:2:0 chroma (2x2 box average).
struct Planes {
  cv::Mat y, cb, cr;
  YCbCrView view() const;
};
Planes to_ycbcr420(const cv::Mat& bgr8);

}  // namespace cdpr::vision::test
