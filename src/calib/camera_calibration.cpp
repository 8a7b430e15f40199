#include "cdpr/calib/camera_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fmt/format.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace cdpr::calib {

namespace {

struct Found {
  std::size_t view;
  std::vector<cv::Point2f> corners;
};

struct Solve {
  cv::Mat k, dist;
  double rms = 0;
  std::vector<double> view_error_px;
};

Solve solve(const std::vector<Found>& found, const std::vector<cv::Point3f>& board, cv::Size size,
            const CameraCalibrationOptions& o) {
  std::vector<std::vector<cv::Point3f>> object(found.size(), board);
  std::vector<std::vector<cv::Point2f>> image;
  for (const auto& f : found) image.push_back(f.corners);
  int flags = 0;
  if (o.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (o.distortion_coefficients == 8) flags |= cv::CALIB_RATIONAL_MODEL;
  Solve s;
  s.k = cv::Mat::eye(3, 3, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  s.rms = cv::calibrateCamera(object, image, size, s.k, s.dist, rvecs, tvecs, flags);
  s.dist = s.dist.reshape(1, 1).colRange(0, o.distortion_coefficients).clone();
  for (std::size_t v = 0; v < found.size(); ++v) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(board, rvecs[v], tvecs[v], s.k, s.dist, projected);
    const double e = cv::norm(image[v], projected, cv::NORM_L2);
    s.view_error_px.push_back(std::sqrt(e * e / static_cast<double>(projected.size())));
  }
  return s;
}

/// The board's inner corners in its own plane, mm (row by row).
std::vector<cv::Point3f> board_points(const CameraCalibrationOptions& o) {
  std::vector<cv::Point3f> board;
  for (int r = 0; r < o.board_rows; ++r) {
    for (int c = 0; c < o.board_cols; ++c) {
      board.emplace_back(static_cast<float>(c * o.square_mm), static_cast<float>(r * o.square_mm), 0.0f);
    }
  }
  return board;
}

/// The image size most views share (ties: the first seen).
cv::Size most_common_size(const std::vector<cv::Mat>& grays) {
  cv::Size size;
  std::size_t best_count = 0;
  for (const auto& g : grays) {
    const auto n = static_cast<std::size_t>(
        std::count_if(grays.begin(), grays.end(), [&](const cv::Mat& h) { return h.size() == g.size(); }));
    if (n > best_count) {
      best_count = n;
      size = g.size();
    }
  }
  return size;
}

}  // namespace

Result<CameraCalibration> calibrate_camera(const std::vector<std::string>& paths, const CameraCalibrationOptions& o) {
  if (o.board_cols < 2 || o.board_rows < 2) return fail("the board needs at least 2x2 inner corners");
  if (!(o.square_mm > 0) || !std::isfinite(o.square_mm)) return fail("the square size must be a positive number");
  if (o.distortion_coefficients != 5 && o.distortion_coefficients != 8) {
    return fail("the distortion model has 5 or 8 coefficients");
  }
  if (paths.size() < 3) return fail(fmt::format("{} images given, a calibration needs at least 3 views", paths.size()));
  const cv::Size pattern(o.board_cols, o.board_rows);
  const std::vector<cv::Point3f> board = board_points(o);
  CameraCalibration out;
  out.options = o;
  // All images are read first: the calibration's image size is the one most views share (ties:
  // the first seen), so one odd image (another camera's, a resized copy) is left out with a note
  // wherever it comes in the list instead of setting the size for all the others.
  std::vector<cv::Mat> grays;
  grays.reserve(paths.size());
  for (const auto& path : paths) {
    cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) return fail(path + ": cannot read the image");
    grays.push_back(std::move(gray));
  }
  const cv::Size size = most_common_size(grays);
  std::vector<Found> found;
  for (std::size_t v = 0; v < paths.size(); ++v) {
    CameraView view;
    view.image = paths[v];
    const cv::Mat& gray = grays[v];
    if (gray.size() != size) {
      view.note = fmt::format("image is {}x{}, the other views are {}x{}", gray.cols, gray.rows, size.width, size.height);
    } else {
      std::vector<cv::Point2f> corners;
      view.found = cv::findChessboardCorners(gray, pattern, corners,
                                             cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (view.found) {
        cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
        found.push_back({v, corners});
      } else {
        view.note = fmt::format("no {}x{} chessboard found", o.board_cols, o.board_rows);
      }
    }
    out.views.push_back(view);
  }
  if (found.size() < 3) return fail(fmt::format("the chessboard was found in {} of {} images, need 3", found.size(), paths.size()));
  Solve s = solve(found, board, size, o);
  // Views far off are left out once, and the rest recalibrated.
  std::vector<Found> kept;
  for (std::size_t i = 0; i < found.size(); ++i) {
    if (s.view_error_px[i] <= o.max_view_error_px) {
      kept.push_back(found[i]);
    } else {
      out.views[found[i].view].note = fmt::format("reprojection error {:.3f} px above {} px", s.view_error_px[i],
                                                  o.max_view_error_px);
      out.views[found[i].view].error_px = s.view_error_px[i];
    }
  }
  if (kept.size() < 3) return fail("fewer than 3 views with a reprojection error below the limit");
  if (kept.size() != found.size()) s = solve(kept, board, size, o);
  for (std::size_t i = 0; i < kept.size(); ++i) {
    out.views[kept[i].view].used = true;
    out.views[kept[i].view].error_px = s.view_error_px[i];
  }
  out.image_width = size.width;
  out.image_height = size.height;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.camera_matrix[3 * r + c] = s.k.at<double>(r, c);
  }
  for (int i = 0; i < s.dist.cols; ++i) out.distortion.push_back(s.dist.at<double>(0, i));
  out.avg_reprojection_error_px = s.rms;
  return out;
}

std::string format_camera_yaml(const CameraCalibration& c) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  const std::time_t now = std::time(nullptr);
  char when[64];
  std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  fs << "calibration_time" << when;
  fs << "image_width" << c.image_width << "image_height" << c.image_height;
  fs << "board_width" << c.options.board_cols << "board_height" << c.options.board_rows;
  fs << "square_size" << c.options.square_mm;
  int flags = 0;
  if (c.options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (c.options.distortion_coefficients == 8) flags |= cv::CALIB_RATIONAL_MODEL;
  fs << "flags" << flags;
  fs << "camera_matrix" << cv::Mat(3, 3, CV_64F, const_cast<double*>(c.camera_matrix.data()));
  fs << "distortion_coefficients"
     << cv::Mat(1, static_cast<int>(c.distortion.size()), CV_64F, const_cast<double*>(c.distortion.data()));
  fs << "avg_reprojection_error" << c.avg_reprojection_error_px;
  std::vector<double> errors;
  std::vector<std::string> images;
  for (const auto& v : c.views) {
    if (!v.used) continue;
    errors.push_back(v.error_px);
    images.push_back(v.image);
  }
  fs << "per_view_reprojection_errors" << cv::Mat(errors, true);
  fs << "views" << "[";
  for (const auto& v : images) fs << v;
  fs << "]";
  fs << "rejected_views" << "[";
  for (const auto& v : c.views) {
    if (!v.used) fs << (v.image + ": " + v.note);
  }
  fs << "]";
  return fs.releaseAndGetString();
}

}  // namespace cdpr::calib
