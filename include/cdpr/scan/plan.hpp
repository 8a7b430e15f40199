// A scan plan (PLAN.csv): per image its file name, the section offset along the object's axis
// (mm) and the view angle about the axis (deg). Parsed from text and formatted to text; the
// caller does the file I/O. Pure; any thread.
#pragma once

#include <string>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::scan {

struct PlanEntry {
  std::string image;
  double offset_mm = 0;
  double angle_deg = 0;
  /// Where the object's axis is displaced in the laser plane for this image (the plane
  /// calibration's frame, mm), relative to the axis calibration's centre for the view: the head
  /// off its calibrated place (a robot scan writes the camera-measured displacement). Optional
  /// columns shift_x_mm,shift_y_mm; 0 without them.
  double shift_x_mm = 0;
  double shift_y_mm = 0;
};

/// Parses `image,offset_mm,angle_deg` rows after that header line (or
/// `image,offset_mm,angle_deg,shift_x_mm,shift_y_mm` rows after that one); blank lines and lines
/// starting with '#' are skipped. Errors name the line.
Result<std::vector<PlanEntry>> parse_plan_csv(const std::string& text);
/// The CSV text of a plan (header included; the shift columns only when a row has a shift).
std::string format_plan_csv(const std::vector<PlanEntry>& plan);
/// sections x views images: offsets first + k pitch, angles j 360 / views, named scan_KKK_JJ.png.
std::vector<PlanEntry> regular_plan(int sections, int views, double first_offset_mm, double pitch_mm);

}  // namespace cdpr::scan
