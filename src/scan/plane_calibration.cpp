#include "cdpr/scan/plane_calibration.hpp"

#include <cmath>

#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace cdpr::scan {

namespace {

cv::Mat camera_matrix(const Lens& l) { return (cv::Mat_<double>(3, 3) << l.fx, 0, l.cx, 0, l.fy, l.cy, 0, 0, 1); }

// Detected corners ordered so that the board's x runs right and its y up in the image.
void canonical_order(std::vector<cv::Point2f>& c, int cols, int rows) {
  if (c[static_cast<std::size_t>(cols - 1)].x < c[0].x) std::reverse(c.begin(), c.end());
  if (c[static_cast<std::size_t>(cols)].y > c[0].y) {  // rows run down: flip them
    std::vector<cv::Point2f> f(c.size());
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i < cols; ++i) f[static_cast<std::size_t>(j * cols + i)] = c[static_cast<std::size_t>((rows - 1 - j) * cols + i)];
    }
    c = std::move(f);
  }
}

std::vector<cv::Point2d> undistorted(const std::vector<cv::Point2d>& px, const std::optional<Lens>& lens) {
  if (!lens || px.empty()) return px;
  std::vector<cv::Point2d> out;
  const cv::Mat k = camera_matrix(*lens);
  cv::undistortPoints(px, out, k, cv::Mat(lens->dist, true), cv::noArray(), k);
  return out;
}

Eigen::Vector2d apply(const Eigen::Matrix3d& h, const cv::Point2d& p) {
  const Eigen::Vector3d q = h * Eigen::Vector3d(p.x, p.y, 1.0);
  return q.head<2>() / q.z();
}

}  // namespace

Result<Lens> parse_camera_yaml(const std::string& text) {
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    cv::Mat k, d;
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
    if (k.rows != 3 || k.cols != 3 || d.empty()) return fail("camera file: no camera_matrix / distortion_coefficients");
    Lens l;
    k.convertTo(k, CV_64F);
    d.convertTo(d, CV_64F);
    l.fx = k.at<double>(0, 0), l.fy = k.at<double>(1, 1), l.cx = k.at<double>(0, 2), l.cy = k.at<double>(1, 2);
    l.dist.assign(d.begin<double>(), d.end<double>());
    fs["image_width"] >> l.width;
    fs["image_height"] >> l.height;
    if (!(l.fx > 0) || !(l.fy > 0)) return fail("camera file: focal lengths must be > 0");
    return l;
  } catch (const cv::Exception&) {
    return fail("camera file: not an OpenCV YAML camera calibration");
  }
}

std::vector<Eigen::Vector2d> PlaneCalibration::to_plane(const std::vector<Eigen::Vector2d>& px) const {
  std::vector<cv::Point2d> p;
  p.reserve(px.size());
  for (const auto& q : px) p.emplace_back(q.x(), q.y());
  p = undistorted(p, lens);
  std::vector<Eigen::Vector2d> out;
  out.reserve(p.size());
  for (const auto& q : p) out.push_back(apply(homography, q));
  return out;
}

Result<PlaneCalibration> calibrate_plane(const PlaneView& img, const BoardSpec& b, const std::optional<Lens>& lens) {
  if (img.empty()) return fail("empty image");
  if (b.cols < 3 || b.rows < 3 || !(b.square_mm > 0)) return fail("board: needs >= 3x3 inner corners and a square > 0 mm");
  if (lens && lens->width > 0 && (lens->width != img.width || lens->height != img.height)) {
    return fail("image is " + std::to_string(img.width) + "x" + std::to_string(img.height) + " but the camera file is for " +
                std::to_string(lens->width) + "x" + std::to_string(lens->height));
  }
  const cv::Mat gray(img.height, img.width, CV_8U, const_cast<std::uint8_t*>(img.data), static_cast<std::size_t>(img.stride));
  std::vector<cv::Point2f> found;
  if (!cv::findChessboardCornersSB(gray, cv::Size(b.cols, b.rows), found, cv::CALIB_CB_ACCURACY) ||
      found.size() != static_cast<std::size_t>(b.cols * b.rows)) {
    return fail("chessboard of " + std::to_string(b.cols) + "x" + std::to_string(b.rows) + " inner corners not found");
  }
  cv::cornerSubPix(gray, found, cv::Size(4, 4), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
  canonical_order(found, b.cols, b.rows);
  std::vector<cv::Point2d> px(found.begin(), found.end()), board;
  for (int j = 0; j < b.rows; ++j) {
    for (int i = 0; i < b.cols; ++i) board.emplace_back(i * b.square_mm, j * b.square_mm);
  }
  const std::vector<cv::Point2d> ideal = undistorted(px, lens);
  const cv::Mat h = cv::findHomography(ideal, board, 0);
  if (h.empty()) return fail("homography fit failed (degenerate corners)");
  PlaneCalibration c;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) c.homography(r, k) = h.at<double>(r, k);
  }
  c.lens = lens;
  c.board = b;
  c.image_width = img.width;
  c.image_height = img.height;
  c.corners = static_cast<int>(px.size());
  const Eigen::Matrix3d inv = c.homography.inverse();
  double sp = 0, sm = 0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    const double em = (apply(c.homography, ideal[i]) - Eigen::Vector2d(board[i].x, board[i].y)).norm();
    const double ep = (apply(inv, board[i]) - Eigen::Vector2d(ideal[i].x, ideal[i].y)).norm();
    sm += em * em;
    sp += ep * ep;
    c.max_mm = std::max(c.max_mm, em);
  }
  c.rms_mm = std::sqrt(sm / static_cast<double>(px.size()));
  c.rms_px = std::sqrt(sp / static_cast<double>(px.size()));
  return c;
}

std::string format_plane_yaml(const PlaneCalibration& c) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "kind" << "laser_plane";
  fs << "image_width" << c.image_width << "image_height" << c.image_height;
  fs << "board_width" << c.board.cols << "board_height" << c.board.rows << "square_size" << c.board.square_mm;
  fs << "homography" << cv::Mat(3, 3, CV_64F, const_cast<double*>(Eigen::Matrix3d(c.homography.transpose()).data())).clone();
  if (c.lens) {
    fs << "camera_matrix" << camera_matrix(*c.lens);
    fs << "distortion_coefficients" << cv::Mat(c.lens->dist, true).reshape(1, 1);
  }
  fs << "corners" << c.corners << "reprojection_rms_px" << c.rms_px << "reprojection_rms_mm" << c.rms_mm
     << "reprojection_max_mm" << c.max_mm;
  return fs.releaseAndGetString();
}

Result<PlaneCalibration> parse_plane_yaml(const std::string& text) {
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    std::string kind;
    fs["kind"] >> kind;
    cv::Mat h;
    fs["homography"] >> h;
    if (kind != "laser_plane" || h.rows != 3 || h.cols != 3) return fail("plane file: not a laser-plane calibration");
    PlaneCalibration c;
    h.convertTo(h, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) c.homography(r, k) = h.at<double>(r, k);
    }
    fs["image_width"] >> c.image_width;
    fs["image_height"] >> c.image_height;
    fs["board_width"] >> c.board.cols;
    fs["board_height"] >> c.board.rows;
    fs["square_size"] >> c.board.square_mm;
    fs["corners"] >> c.corners;
    fs["reprojection_rms_px"] >> c.rms_px;
    fs["reprojection_rms_mm"] >> c.rms_mm;
    fs["reprojection_max_mm"] >> c.max_mm;
    if (!fs["camera_matrix"].empty()) {
      auto l = parse_camera_yaml(text);
      if (!l) return std::unexpected(l.error());
      l->width = c.image_width;
      l->height = c.image_height;
      c.lens = *l;
    }
    if (!c.homography.allFinite()) return fail("plane file: homography is not finite");
    return c;
  } catch (const cv::Exception&) {
    return fail("plane file: not an OpenCV YAML laser-plane calibration");
  }
}

}  // namespace cdpr::scan
