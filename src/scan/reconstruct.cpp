#include "cdpr/scan/reconstruct.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <thread>

#include "cdpr/scan/segment.hpp"

namespace cdpr::scan {

namespace {

// Every image's segment, on up to `threads` threads (the trace extraction is most of the time).
std::vector<Result<Segment>> segments_of(const std::vector<ScanImage>& images, const PlaneCalibration& plane,
                                         const ReconstructOptions& o) {
  std::vector<Result<Segment>> out(images.size(), fail("not extracted"));
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < images.size(); i = next++) {
      out[i] = plane_segment(images[i].image, plane, o.trace, o.min_points);
    }
  };
  const int n = std::clamp(o.threads, 1, 16);
  std::vector<std::jthread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(work);
  work();
  return out;
}

}  // namespace

void fit_axis_line(const std::vector<double>& z, const std::vector<Eigen::Vector2d>& c, Eigen::Vector2d& at0,
                   Eigen::Vector2d& slope) {
  const double n = static_cast<double>(z.size());
  double sz = 0, szz = 0;
  Eigen::Vector2d sc = Eigen::Vector2d::Zero(), szc = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < z.size(); ++k) {
    sz += z[k];
    szz += z[k] * z[k];
    sc += c[k];
    szc += z[k] * c[k];
  }
  const double den = n * szz - sz * sz;
  slope = z.size() > 1 && den > 0 ? Eigen::Vector2d((n * szc - sz * sc) / den) : Eigen::Vector2d::Zero();
  at0 = n > 0 ? Eigen::Vector2d((sc - slope * sz) / n) : Eigen::Vector2d::Zero();
}

Result<Reconstruction> reconstruct_scan(const std::vector<ScanImage>& images, const PlaneCalibration& plane,
                                        const AxisCalibration& axis, const ReconstructOptions& o) {
  if (images.empty()) return fail("no images to reconstruct");
  const auto segs = segments_of(images, plane, o);
  // Sections by offset (plan offsets equal to 1 um are one section), views in the plan's order.
  std::map<long long, ReconstructedSection> by_offset;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const auto& e = images[i].entry;
    if (!segs[i]) return fail(e.image + ": " + segs[i].error().message);
    auto& s = by_offset[std::llround(e.offset_mm * 1000.0)];
    s.offset_mm = e.offset_mm;
    s.images.push_back(e.image);
    ViewPoints v;
    v.view = static_cast<int>(s.views.size());
    v.angle_deg = e.angle_deg;
    // The head displaced from where the axis was calibrated moves the axis in the plane with it.
    const Eigen::Vector2d centre = axis.centre_for(e.angle_deg) + Eigen::Vector2d(e.shift_x_mm, e.shift_y_mm);
    v.points_mm = to_object_frame(segs[i]->points_mm, centre, e.angle_deg);
    v.confidence = segs[i]->confidence;
    s.views.push_back(std::move(v));
  }
  Reconstruction r;
  std::vector<double> z;
  std::vector<Eigen::Vector2d> c;
  for (auto& [key, s] : by_offset) {
    auto p = build_profile(s.views, o.profile);
    if (!p) return fail("section at " + std::to_string(s.offset_mm) + " mm: " + p.error().message);
    s.profile = std::move(*p);
    z.push_back(s.offset_mm);
    c.push_back(s.profile.centroid_mm);
    r.sections.push_back(std::move(s));
  }
  fit_axis_line(z, c, r.axis_at0, r.axis_slope);
  r.axis_drift_mm = r.axis_slope.norm() * (z.back() - z.front());
  return r;
}

}  // namespace cdpr::scan
