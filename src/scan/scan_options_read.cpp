#include "cdpr/scan/scan_options.hpp"

#include <cmath>
#include <filesystem>

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

namespace {

// The axes a rotary axis may be on: grbl's letters after the four cable axes X Y Z A.
constexpr std::string_view kRotaryLetters = "BCUVW";

Eigen::Vector2d left_of(const Eigen::Vector2d& d) { return {-d.y(), d.x()}; }

}  // namespace

double ScanConfig::offset_at(const Eigen::Vector2d& pose_mm) const {
  return (pose_mm + head_offset_mm - axis_point_mm).dot(axis_direction);
}

double ScanConfig::lateral_at(const Eigen::Vector2d& pose_mm) const {
  return (pose_mm + head_offset_mm - axis_point_mm).dot(left_of(axis_direction));
}

Eigen::Vector2d ScanConfig::pose_for(double offset_mm) const {
  return axis_point_mm + offset_mm * axis_direction - head_offset_mm;
}

void parse_scan_section(YamlMap& m, ScanConfig& out, const std::string& dir) {
  std::string axis;
  if (m.read("rotary_axis", axis)) {
    if (axis.size() != 1 || kRotaryLetters.find(axis[0]) == std::string_view::npos) {
      m.fail("rotary_axis", "expected one grbl axis letter B, C, U, V or W (X Y Z A drive the cables), got '" + axis + "'");
    }
    out.rotary_axis = axis[0];
  }
  if (m.read("capture", out.capture)) {
    if (out.capture.empty()) m.fail("capture", "expected sim, a V4L2 device (/dev/videoN) or a folder of images");
    if (out.capture != "sim" && out.capture.rfind("/dev/", 0) != 0) {
      // A folder of images, relative to the config file like capture.files_path.
      if (out.capture.front() != '/') out.capture = dir + "/" + out.capture;
      std::error_code ec;
      if (!std::filesystem::is_directory(out.capture, ec)) {
        m.fail("capture", "'" + out.capture + "' is neither sim, a V4L2 device (/dev/...) nor a folder");
      }
    }
  }
  m.read("rotary_feed_deg_min", out.rotary_feed_deg_min, Range{1, 1e6});
  m.read("settle_s", out.settle_s, Range{0, 60});
  m.read("offset_frames", out.offset_frames, Range{1, 1000});
  m.read("speed_mm_s", out.speed_mm_s, Range{0.1, 10000});
  m.read("axis_point_mm", out.axis_point_mm, Range{-1e5, 1e5});
  if (m.read("axis_direction", out.axis_direction, Range{-1e5, 1e5})) {
    const double n = out.axis_direction.norm();
    if (!(n > 1e-9)) m.fail("axis_direction", "expected a non-zero direction");
    out.axis_direction /= n;
  }
  m.read("head_offset_mm", out.head_offset_mm, Range{-1e4, 1e4});
  if (m.read("lateral_in_plane", out.lateral_in_plane, Range{-1e5, 1e5})) {
    const double n = out.lateral_in_plane.norm();
    if (!(n > 1e-9)) m.fail("lateral_in_plane", "expected a non-zero direction");
    out.lateral_in_plane /= n;
  }
  if (m.read("sim_solid", out.sim_solid) && out.sim_solid != "cylinder" && out.sim_solid != "connector") {
    m.fail("sim_solid", "expected cylinder or connector, got '" + out.sim_solid + "'");
  }
  m.read("sim_axis_mm", out.sim_axis_mm, Range{-5, 5});
  m.finish();
}

}  // namespace cdpr
