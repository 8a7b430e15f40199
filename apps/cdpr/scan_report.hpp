// The files of `cdpr scan reconstruct` besides the meshes: the sections as CSV, the report in
// Markdown and its PNG plots (one section's raw segments coloured by view, its filtered profile
// over the raw points, a 3D view of the stacked sections), drawn with OpenCV.
#pragma once

#include <string>

#include "cdpr/scan/axis_calibration.hpp"
#include "cdpr/scan/mesh.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/reconstruct.hpp"

namespace cdpr::cli {

/// `section,offset_mm,point,x_mm,y_mm`: every section's filtered profile, object frame.
std::string sections_csv(const scan::Reconstruction& r);

/// PNG bytes of the plots; `section` indexes r.sections.
std::string plot_segments_png(const scan::Reconstruction& r, std::size_t section);
std::string plot_profile_png(const scan::Reconstruction& r, std::size_t section);
std::string plot_stack_png(const scan::Reconstruction& r);

struct ReportInputs {
  const scan::Reconstruction& rec;
  const scan::PlaneCalibration& plane;
  const scan::AxisCalibration& axis;
  const scan::Mesh& mesh;
  scan::MeshCheck check;
  double volume_mm3 = 0;
  std::array<double, 2> span{};
  std::size_t plotted_section = 0;
};

/// report.md, naming the PNGs segments.png, profile.png and stack.png beside it.
std::string report_markdown(const ReportInputs& in);

}  // namespace cdpr::cli
