#include "scan_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command.hpp"

namespace cdpr::cli {

namespace {

using V2 = Eigen::Vector2d;

// Eight view colours (BGR), distinct on white.
const cv::Scalar kViewColour[8] = {{200, 60, 30}, {40, 140, 240}, {60, 170, 60}, {40, 40, 210},
                                   {170, 80, 170}, {20, 110, 140}, {180, 120, 230}, {110, 110, 110}};

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// A plot of object-frame millimetres with equal scale on both axes, y up, a 5 mm grid.
class Plot {
 public:
  Plot(V2 lo, V2 hi, const std::string& title) : img_(760, 900, CV_8UC3, cv::Scalar(255, 255, 255)) {
    const V2 span = (hi - lo).cwiseMax(V2(1e-3, 1e-3));
    scale_ = std::min((img_.cols - 2.0 * kMargin) / span.x(), (img_.rows - 2.0 * kMargin) / span.y());
    centre_ = 0.5 * (lo + hi);
    for (double g = 5.0 * std::floor(lo.x() / 5.0); g <= hi.x(); g += 5.0) line({g, lo.y()}, {g, hi.y()}, {225, 225, 225}, 1);
    for (double g = 5.0 * std::floor(lo.y() / 5.0); g <= hi.y(); g += 5.0) line({lo.x(), g}, {hi.x(), g}, {225, 225, 225}, 1);
    for (double g = 10.0 * std::ceil(lo.x() / 10.0); g <= hi.x(); g += 10.0) text({g, lo.y()}, fmt("%.0f", g), 0, 18);
    for (double g = 10.0 * std::ceil(lo.y() / 10.0); g <= hi.y(); g += 10.0) text({lo.x(), g}, fmt("%.0f", g), -34, 4);
    cv::putText(img_, title, {20, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img_, "mm (object frame)", {img_.cols - 200, img_.rows - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {90, 90, 90}, 1,
                cv::LINE_AA);
  }
  cv::Point2f px(const V2& p) const {
    return {static_cast<float>(0.5 * img_.cols + (p.x() - centre_.x()) * scale_),
            static_cast<float>(0.5 * img_.rows - (p.y() - centre_.y()) * scale_)};
  }
  void line(const V2& a, const V2& b, const cv::Scalar& c, int w) { cv::line(img_, px(a), px(b), c, w, cv::LINE_AA); }
  void dot(const V2& p, const cv::Scalar& c) { cv::circle(img_, px(p), 1, c, cv::FILLED, cv::LINE_AA); }
  void text(const V2& at, const std::string& s, int dx, int dy) {
    const cv::Point2f p = px(at);
    cv::putText(img_, s, {static_cast<int>(p.x) + dx, static_cast<int>(p.y) + dy}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {60, 60, 60}, 1,
                cv::LINE_AA);
  }
  void legend(int row, const std::string& s, const cv::Scalar& c) {
    cv::circle(img_, {img_.cols - 170, 52 + 20 * row}, 5, c, cv::FILLED, cv::LINE_AA);
    cv::putText(img_, s, {img_.cols - 158, 57 + 20 * row}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  }
  std::string png() const { return png_of(img_); }
  static std::string png_of(const cv::Mat& m) {
    std::vector<unsigned char> buf;
    cv::imencode(".png", m, buf);
    return {buf.begin(), buf.end()};
  }
  const cv::Mat& mat() const { return img_; }

 private:
  static constexpr double kMargin = 60;
  cv::Mat img_;
  double scale_ = 1;
  V2 centre_ = V2::Zero();
};

void bounds(const scan::ReconstructedSection& s, V2& lo, V2& hi) {
  lo = V2::Constant(1e300);
  hi = V2::Constant(-1e300);
  for (const auto& v : s.views) {
    for (const V2& p : v.points_mm) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  lo -= V2(2, 2);
  hi += V2(2, 2);
}

}  // namespace

std::string sections_csv(const scan::Reconstruction& r) {
  std::string s = "section,offset_mm,point,x_mm,y_mm\n";
  char b[128];
  for (std::size_t k = 0; k < r.sections.size(); ++k) {
    const auto& p = r.sections[k].profile.profile;
    for (std::size_t i = 0; i < p.size(); ++i) {
      std::snprintf(b, sizeof b, "%zu,%.4f,%zu,%.5f,%.5f\n", k, r.sections[k].offset_mm, i, p[i].x(), p[i].y());
      s += b;
    }
  }
  return s;
}

std::string plot_segments_png(const scan::Reconstruction& r, std::size_t k) {
  const auto& s = r.sections.at(k);
  V2 lo, hi;
  bounds(s, lo, hi);
  Plot plot(lo, hi, "Raw segments by view, section at " + fmt("%.2f", s.offset_mm) + " mm");
  for (const auto& v : s.views) {
    const cv::Scalar c = kViewColour[static_cast<std::size_t>(v.view) % 8];
    for (const V2& p : v.points_mm) plot.dot(p, c);
    plot.legend(v.view, "view " + std::to_string(v.view) + " (" + fmt("%.0f", v.angle_deg) + " deg)", c);
  }
  return plot.png();
}

namespace {

// The profile over the raw points (a zoom names its own finer grid in the legend).
void draw_profile(Plot& plot, const scan::ReconstructedSection& s, double dot_grid_mm) {
  for (const auto& v : s.views) {
    for (const V2& q : v.points_mm) plot.dot(q, {170, 170, 170});
  }
  const auto& p = s.profile.profile;
  for (std::size_t i = 0; i < p.size(); ++i) plot.line(p[i], p[(i + 1) % p.size()], {160, 40, 20}, 1);
  plot.legend(0, "raw points", {170, 170, 170});
  plot.legend(1, "filtered profile", {160, 40, 20});
  if (dot_grid_mm > 0) plot.legend(2, "grid " + fmt("%.2f", dot_grid_mm) + " mm", {225, 225, 225});
}

}  // namespace

std::string plot_profile_png(const scan::Reconstruction& r, std::size_t k) {
  const auto& s = r.sections.at(k);
  const auto& p = s.profile;
  V2 lo, hi;
  bounds(s, lo, hi);
  Plot whole(lo, hi, "Filtered profile at " + fmt("%.2f", s.offset_mm) + " mm: " + std::to_string(p.efd.harmonics()) +
                         " harmonics, noise " + fmt("%.4f", p.noise_mm) + " mm, residual rms " + fmt("%.4f", p.residual_rms_mm) +
                         " mm");
  draw_profile(whole, s, 0);
  // Beside it, 1 mm around the merged point furthest from the filtered profile: where the filter
  // moved the data most, at the scale of the tolerance.
  V2 worst = p.merged.empty() ? V2::Zero() : p.merged.front();
  double far = -1;
  for (const V2& q : p.merged) {
    const double d = scan::distance_to_polygon(q, p.profile);
    if (d > far) far = d, worst = q;
  }
  Plot zoom(worst - V2(0.5, 0.5), worst + V2(0.5, 0.5),
            "Zoom: 1 mm around (" + fmt("%.2f", worst.x()) + ", " + fmt("%.2f", worst.y()) + "), furthest merged point " +
                fmt("%.4f", far) + " mm");
  for (int g = -5; g <= 5; ++g) {  // a 0.1 mm grid
    zoom.line(worst + V2(0.1 * g, -0.5), worst + V2(0.1 * g, 0.5), {235, 235, 235}, 1);
    zoom.line(worst + V2(-0.5, 0.1 * g), worst + V2(0.5, 0.1 * g), {235, 235, 235}, 1);
  }
  draw_profile(zoom, s, 0.1);
  cv::Mat both;
  cv::hconcat(whole.mat(), zoom.mat(), both);
  return Plot::png_of(both);
}

std::string plot_stack_png(const scan::Reconstruction& r) {
  // An orthographic view from 35 deg azimuth and 25 deg elevation; rings coloured along the axis.
  const double az = 35.0 * CV_PI / 180, el = 25.0 * CV_PI / 180;
  auto project = [&](const V2& p, double z) {
    const double x = std::cos(az) * p.x() - std::sin(az) * z;
    const double d = std::sin(az) * p.x() + std::cos(az) * z;
    return V2(x, std::cos(el) * p.y() - std::sin(el) * d);
  };
  std::vector<std::vector<V2>> rings;
  V2 lo = V2::Constant(1e300), hi = V2::Constant(-1e300);
  for (const auto& s : r.sections) {
    std::vector<V2> ring;
    for (const V2& p : scan::resample_ring(s.profile.profile, 360)) {
      ring.push_back(project(p, s.offset_mm));
      lo = lo.cwiseMin(ring.back());
      hi = hi.cwiseMax(ring.back());
    }
    rings.push_back(std::move(ring));
  }
  Plot plot(lo - V2(2, 2), hi + V2(2, 2), "Stacked sections (" + std::to_string(r.sections.size()) + "), 3D view");
  for (std::size_t i = 0; i < 360; i += 15) {  // lines along the axis between the rings
    for (std::size_t k = 0; k + 1 < rings.size(); ++k) plot.line(rings[k][i], rings[k + 1][i], {200, 200, 200}, 1);
  }
  for (std::size_t k = 0; k < rings.size(); ++k) {
    const double t = rings.size() > 1 ? static_cast<double>(k) / static_cast<double>(rings.size() - 1) : 0.0;
    const cv::Scalar c(255 * (1 - t), 60, 255 * t);
    for (std::size_t i = 0; i < rings[k].size(); ++i) plot.line(rings[k][i], rings[k][(i + 1) % rings[k].size()], c, 1);
  }
  plot.legend(0, "first " + fmt("%.2f", r.sections.front().offset_mm) + " mm", {255, 60, 0});
  plot.legend(1, "last " + fmt("%.2f", r.sections.back().offset_mm) + " mm", {0, 60, 255});
  return plot.png();
}

std::string report_markdown(const ReportInputs& in) {
  std::ostringstream o;
  o << "# Scan reconstruction\n\n";
  o << "Plane calibration: " << in.plane.corners << " corners, reprojection RMS " << fmt("%.4f", in.plane.rms_px) << " px / "
    << fmt("%.5f", in.plane.rms_mm) << " mm. Calibration cylinder: radius " << fmt("%.5f", in.axis.radius_mm) << " mm (true "
    << fmt("%.3f", in.axis.radius_true_mm) << "), f_cyl " << fmt("%.6f", in.axis.f_cyl) << " +- " << fmt("%.6f", in.axis.f_cyl_sigma)
    << " (a check, not applied), " << in.axis.views.size() << " views.\n\n";
  o << "| section | offset mm | views | raw points | outliers | merged | noise mm | harmonics | residual RMS mm | "
       "residual max mm | area mm^2 | centroid x, y mm |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < in.rec.sections.size(); ++k) {
    const auto& s = in.rec.sections[k];
    const auto& p = s.profile;
    o << "| " << k << " | " << fmt("%.3f", s.offset_mm) << " | " << s.views.size() << " | " << p.raw_points << " | " << p.outliers
      << " | " << p.merged.size() << " | " << fmt("%.4f", p.noise_mm) << " | " << p.efd.harmonics() << " | "
      << fmt("%.4f", p.residual_rms_mm) << " | " << fmt("%.4f", p.residual_max_mm) << " | " << fmt("%.2f", p.area_mm2) << " | "
      << fmt("%.4f", p.centroid_mm.x()) << ", " << fmt("%.4f", p.centroid_mm.y()) << " |\n";
  }
  o << "\nAxis: the sections' centroids on a line with slope (" << fmt("%.5f", in.rec.axis_slope.x()) << ", "
    << fmt("%.5f", in.rec.axis_slope.y()) << ") mm/mm, " << fmt("%.4f", in.rec.axis_drift_mm)
    << " mm over the scan (a change of the section's shape moves its centroid too).\n\n";
  o << "Mesh (mesh.stl, mesh.ply): " << in.mesh.vertices.size() << " vertices, " << in.mesh.triangles.size() << " triangles, "
    << (in.check.watertight() ? "watertight" : "NOT watertight") << " (" << in.check.boundary_edges << " open edges, "
    << in.check.non_manifold_edges << " non-manifold), volume " << fmt("%.2f", in.volume_mm3) << " mm^3 over "
    << fmt("%.2f", in.span[0]) << " .. " << fmt("%.2f", in.span[1]) << " mm along the axis.\n\n";
  const auto& shown = in.rec.sections.at(in.plotted_section);
  o << "Section at " << fmt("%.2f", shown.offset_mm) << " mm, raw segments by view:\n\n![segments](segments.png)\n\n";
  o << "Its filtered profile (elliptic Fourier descriptors) over the raw points:\n\n![profile](profile.png)\n\n";
  o << "The stacked sections:\n\n![stack](stack.png)\n";
  return o.str();
}

}  // namespace cdpr::cli
