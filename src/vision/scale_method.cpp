#include "cdpr/vision/scale_method.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace cdpr::vision {

namespace {
double dist(Point2 a, Point2 b) { return std::hypot(a.x - b.x, a.y - b.y); }
}  // namespace

std::vector<ScaleSquare> find_squares_scale(const BgrView& frame, const VisionConfig& cfg) {
  std::vector<ScaleSquare> out;
  if (frame.data == nullptr || frame.width <= 0 || frame.height <= 0 || frame.channels != 3) return out;
  const cv::Mat bgr(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.data),
                    static_cast<std::size_t>(frame.stride));
  // E = 0.701 R - 0.587 G - 0.114 B, saturated into 8 bits (negative values clip to 0).
  cv::Mat e;
  const cv::Matx13f m(-0.114f, -0.587f, 0.701f);
  cv::transform(bgr, e, m);
  cv::Mat bin;
  cv::threshold(e, bin, cfg.excess_red_threshold - 1, 255, cv::THRESH_BINARY);
  if (cfg.erode_iterations > 0) cv::erode(bin, bin, cv::Mat(), cv::Point(-1, -1), cfg.erode_iterations);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(bin, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  std::vector<cv::Point> poly;
  for (const auto& c : contours) {
    const double perim = cv::arcLength(c, true);
    if (perim < 4 * cfg.min_landmark_px * 0.8 || perim > 4 * cfg.max_landmark_px * 1.2) continue;
    cv::approxPolyDP(c, poly, 0.04 * perim, true);
    if (poly.size() != 4 || !cv::isContourConvex(poly)) continue;
    // Order TL, TR, BR, BL by the diagonal extremes.
    std::array<Point2, 4> q;
    std::array<Point2, 4> pts;
    for (std::size_t i = 0; i < 4; ++i) pts[i] = {double(poly[i].x), double(poly[i].y)};
    auto pick = [&](auto key) {
      return *std::max_element(pts.begin(), pts.end(), [&](Point2 a, Point2 b) { return key(a) < key(b); });
    };
    q[0] = pick([](Point2 p) { return -(p.x + p.y); });
    q[1] = pick([](Point2 p) { return p.x - p.y; });
    q[2] = pick([](Point2 p) { return p.x + p.y; });
    q[3] = pick([](Point2 p) { return p.y - p.x; });
    double smin = 1e18, smax = 0, ssum = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const double s = dist(q[i], q[(i + 1) % 4]);
      smin = std::min(smin, s);
      smax = std::max(smax, s);
      ssum += s;
    }
    if (smax > (1 + cfg.square_tolerance) * smin) continue;  // tilted or rectangular blob
    const double area = cv::contourArea(c);
    if (area < 0.8 * smin * smin) continue;                   // not filled like a square (disks)
    ScaleSquare s;
    s.corners_px = q;
    s.center_px = {(q[0].x + q[1].x + q[2].x + q[3].x) / 4, (q[0].y + q[1].y + q[2].y + q[3].y) / 4};
    s.side_px = ssum / 4;
    if (s.side_px < cfg.min_landmark_px || s.side_px > cfg.max_landmark_px) continue;
    out.push_back(s);
  }
  return out;
}

namespace {

// Classify by size: the effector is the square that is effector/pulley times larger than the
// others (-1 if none); the upper-left pulley the topmost-leftmost of the others (-1 if none).
void pick_effector_and_ul(const std::vector<ScaleSquare>& squares, double ratio, int& eff, int& ul) {
  eff = -1;
  ul = -1;
  double best = 0.2;
  for (std::size_t i = 0; i < squares.size(); ++i) {
    for (std::size_t j = 0; j < squares.size(); ++j) {
      if (i == j) continue;
      const double err = std::abs(squares[i].side_px / squares[j].side_px / ratio - 1);
      if (err < best) {
        best = err;
        eff = static_cast<int>(i);
      }
    }
  }
  double best_key = 1e18;
  for (std::size_t j = 0; j < squares.size(); ++j) {
    if (static_cast<int>(j) == eff) continue;
    if (eff >= 0 && std::abs(squares[j].side_px * ratio / squares[static_cast<std::size_t>(eff)].side_px - 1) > 0.2) continue;
    const double key = squares[j].center_px.x + squares[j].center_px.y;
    if (key < best_key) {
      best_key = key;
      ul = static_cast<int>(j);
    }
  }
}

LandmarkResult scale_landmark(const ScaleSquare& q, const std::string& name, double size_mm, bool fixed,
                              double scale) {
  LandmarkResult l;
  l.name = name;
  l.size_mm = size_mm;
  l.fixed = fixed;
  l.corners_px = q.corners_px;
  l.center_px = q.center_px;
  l.side_px = q.side_px;
  l.measured_size_mm = q.side_px / scale;
  l.edge_sigma_px = 0.5;
  return l;
}

}  // namespace

void detect_scale(const BgrView& frame, const VisionConfig& cfg, DetectionResult& out) {
  out.ok = false;
  out.error.clear();
  out.mode = "scale";
  out.tracked = false;
  out.landmarks.clear();
  out.has_effector = false;
  out.scale_px_per_mm = 0;
  const std::vector<ScaleSquare> squares = find_squares_scale(frame, cfg);
  if (squares.empty()) {
    out.error = "no red square found";
    return;
  }
  const auto& ul_cfg = cfg.fixed_landmarks.front();
  const double ratio = cfg.effector_size_mm / ul_cfg.size_mm;
  int eff, ul;
  pick_effector_and_ul(squares, ratio, eff, ul);
  if (ul < 0) {
    out.error = "landmark " + ul_cfg.name + " not found";
    return;
  }
  const ScaleSquare& u = squares[static_cast<std::size_t>(ul)];
  const double scale = dist(u.corners_px[0], u.corners_px[1]) / ul_cfg.size_mm;  // top edge / size
  out.scale_px_per_mm = scale;
  out.landmarks.push_back(scale_landmark(u, ul_cfg.name, ul_cfg.size_mm, true, scale));
  if (eff < 0) {
    out.error = "effector landmark not found";
    return;
  }
  const ScaleSquare& e = squares[static_cast<std::size_t>(eff)];
  out.landmarks.push_back(scale_landmark(e, "effector", cfg.effector_size_mm, false, scale));
  out.has_effector = true;
  out.effector.center_px = e.center_px;
  const double dx = e.center_px.x - u.center_px.x, dy = e.center_px.y - u.center_px.y;
  out.effector.position_mm = {ul_cfg.center_mm.x() + dx / scale, ul_cfg.center_mm.y() + dy / scale};
  // Pixel corners: +-0.5 px uniform per coordinate (0.29 px), centres from 4 corners (0.14 px
  // each), scale from one edge of 2 corners (0.41 px over the top edge).
  const double sc = std::sqrt(2.0) * 0.144;
  const double rel = 0.41 / (scale * ul_cfg.size_mm);
  out.effector.sigma_mm = {std::hypot(sc, rel * std::abs(dx)) / scale, std::hypot(sc, rel * std::abs(dy)) / scale};
  out.ok = true;
}

}  // namespace cdpr::vision
