#include "cdpr/scan/axis_calibration.hpp"

#include <cmath>

#include <opencv2/core.hpp>

namespace cdpr::scan {

namespace {

double angle_gap(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

}  // namespace

Eigen::Vector2d AxisCalibration::centre_for(double angle_deg) const {
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  int n = 0;
  for (const auto& v : views) {
    if (angle_gap(v.angle_deg, angle_deg) <= 0.5) {
      s += v.fit.centre;
      ++n;
    }
  }
  return n > 0 ? Eigen::Vector2d(s / n) : centre_mm;
}

Result<AxisCalibration> combine_axis_views(std::vector<AxisView> views, double radius_true_mm) {
  if (views.empty()) return fail("calibration cylinder: no views");
  if (!(radius_true_mm > 0)) return fail("calibration cylinder: the true radius must be > 0");
  AxisCalibration a;
  a.radius_true_mm = radius_true_mm;
  double sw = 0, swr = 0, sr = 0, srr = 0;
  for (const auto& v : views) {
    const double w = 1.0 / std::max(1e-12, v.fit.sigma_r * v.fit.sigma_r);
    sw += w;
    swr += w * v.fit.radius;
    sr += v.fit.radius;
    srr += v.fit.radius * v.fit.radius;
    a.centre_mm += v.fit.centre;
  }
  const double n = static_cast<double>(views.size());
  a.centre_mm /= n;
  a.radius_mm = swr / sw;
  a.radius_std_mm = views.size() > 1 ? std::sqrt(std::max(0.0, (srr - sr * sr / n) / (n - 1))) : 0.0;
  // The standard error: the larger of the fits' own and the views' scatter over sqrt(n).
  a.radius_se_mm = std::max(std::sqrt(1.0 / sw), a.radius_std_mm / std::sqrt(n));
  a.f_cyl = radius_true_mm / a.radius_mm;
  a.f_cyl_sigma = a.f_cyl * a.radius_se_mm / a.radius_mm;
  a.views = std::move(views);
  return a;
}

std::string format_axis_yaml(const AxisCalibration& a) {
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "kind" << "scan_axis";
  fs << "radius_true_mm" << a.radius_true_mm << "radius_mm" << a.radius_mm << "radius_std_mm" << a.radius_std_mm
     << "radius_se_mm" << a.radius_se_mm << "f_cyl" << a.f_cyl << "f_cyl_sigma" << a.f_cyl_sigma;
  fs << "centre_mm" << std::vector<double>{a.centre_mm.x(), a.centre_mm.y()};
  fs << "views" << "[";
  for (const auto& v : a.views) {
    fs << "{" << "image" << v.image << "angle_deg" << v.angle_deg << "offset_mm" << v.offset_mm << "centre_mm"
       << std::vector<double>{v.fit.centre.x(), v.fit.centre.y()} << "radius_mm" << v.fit.radius << "sigma_cx_mm"
       << v.fit.sigma_cx << "sigma_cy_mm" << v.fit.sigma_cy << "sigma_r_mm" << v.fit.sigma_r << "rms_mm" << v.fit.rms
       << "points" << static_cast<int>(v.fit.n) << "}";
  }
  fs << "]";
  return fs.releaseAndGetString();
}

Result<AxisCalibration> parse_axis_yaml(const std::string& text) {
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    std::string kind;
    fs["kind"] >> kind;
    if (kind != "scan_axis") return fail("axis file: not a scan-axis calibration");
    std::vector<AxisView> views;
    for (const auto& node : fs["views"]) {
      AxisView v;
      std::vector<double> c;
      node["image"] >> v.image;
      node["angle_deg"] >> v.angle_deg;
      node["offset_mm"] >> v.offset_mm;
      node["centre_mm"] >> c;
      node["radius_mm"] >> v.fit.radius;
      node["sigma_cx_mm"] >> v.fit.sigma_cx;
      node["sigma_cy_mm"] >> v.fit.sigma_cy;
      node["sigma_r_mm"] >> v.fit.sigma_r;
      node["rms_mm"] >> v.fit.rms;
      if (c.size() != 2 || !std::isfinite(c[0]) || !std::isfinite(c[1])) return fail("axis file: a view without centre_mm");
      v.fit.centre = {c[0], c[1]};
      views.push_back(std::move(v));
    }
    double r = 0;
    fs["radius_true_mm"] >> r;
    return combine_axis_views(std::move(views), r);
  } catch (const cv::Exception&) {
    return fail("axis file: not an OpenCV YAML scan-axis calibration");
  }
}

}  // namespace cdpr::scan
