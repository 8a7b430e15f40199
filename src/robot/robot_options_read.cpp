#include "cdpr/robot/robot_options.hpp"

#include <cmath>

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

namespace {
double signed_area2(const std::array<Eigen::Vector2d, kCables>& a);

// The anchor polygon must be convex so "inside with a margin" is a set of half-planes.
void check_anchor_polygon(YamlMap& m, const std::array<Eigen::Vector2d, kCables>& a) {
  if (std::abs(signed_area2(a)) < 1.0) m.fail("anchors_mm", "the four anchors enclose no area");
  double sign = 0;
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d e1 = a[(i + 1) % kCables] - a[i];
    const Eigen::Vector2d e2 = a[(i + 2) % kCables] - a[(i + 1) % kCables];
    const double c = e1.x() * e2.y() - e1.y() * e2.x();
    if (sign == 0) sign = c;
    if (c * sign <= 0) m.fail("anchors_mm", "anchors must be listed around a convex polygon");
  }
}
}  // namespace

void parse_robot_section(YamlMap& m, RobotConfig& out, bool main_file) {
  const Range coord{-1e5, 1e5};
  if (main_file) {
    m.require("anchors_mm", out.anchors_mm, coord);
  } else {
    m.read("anchors_mm", out.anchors_mm, coord);
  }
  if (m.has("anchors_mm")) check_anchor_polygon(m, out.anchors_mm);
  m.read("platform_offsets_mm", out.platform_offsets_mm, Range{-1000, 1000});
  m.read("pulley_radius_mm", out.pulley_radius_mm, Range{0, 500});
  m.read("pulley_inlet_deg", out.pulley_inlet_deg, Range{-360, 360});
  m.read("home_mm", out.home_mm, coord);
  m.read("workspace_margin_mm", out.workspace_margin_mm, Range{0, 1e4});
  m.read("cable_min_mm", out.cable_min_mm, Range{0, 1e5});
  m.read("cable_max_mm", out.cable_max_mm, Range{1, 1e5});
  m.read("external_force_N", out.external_force_N, Range{-1e5, 1e5});
  m.read("tension_min_N", out.tension_min_N, Range{0, 1e6});
  m.read("tension_max_N", out.tension_max_N, Range{0, 1e6});
  if (out.cable_max_mm <= out.cable_min_mm) {
    m.fail(m.has("cable_max_mm") ? "cable_max_mm" : "cable_min_mm", "cable_max_mm must exceed cable_min_mm");
  }
  if (out.tension_max_N <= out.tension_min_N) {
    m.fail(m.has("tension_max_N") ? "tension_max_N" : "tension_min_N",
           "tension_max_N must exceed tension_min_N");
  }
  m.finish();
}

void parse_drives_section(YamlMap& m, DrivesConfig& out) {
  m.read("full_steps_per_rev", out.full_steps_per_rev, Range{1, 100000});
  m.read("microsteps", out.microsteps, Range{1, 256});
  m.read("gear_ratio", out.gear_ratio, Range{0.01, 1000});
  m.read("drum_diameter_mm", out.drum_diameter_mm, Range{1, 1000});
  m.read("cable_diameter_mm", out.cable_diameter_mm, Range{0, 100});
  m.read("effective_diameter_mm", out.effective_diameter_mm, Range{1, 2000});
  m.read("length_at_zero_steps_mm", out.length_at_zero_steps_mm, Range{0, 1e5});
  if (m.read("direction", out.direction, Range{-1, 1})) {
    for (int d : out.direction) {
      if (d == 0) m.fail("direction", "each direction must be +1 or -1");
    }
  }
  m.finish();
}

namespace {
// Twice the signed area of the anchor polygon (image frame, +y down: positive = clockwise on screen).
double signed_area2(const std::array<Eigen::Vector2d, kCables>& a) {
  double s = 0;
  for (int i = 0; i < kCables; ++i) {
    const auto& p = a[i];
    const auto& q = a[(i + 1) % kCables];
    s += p.x() * q.y() - q.x() * p.y();
  }
  return s;
}
}  // namespace

void finalize_robot_config(RobotConfig& robot, DrivesConfig& drives, const std::string& file) {
  const auto& a = robot.anchors_mm;
  if (!robot.home_mm) {
    // DESIGN.md: x = half the spacing of the upper pulley centres, y = half the frame height.
    const double x = 0.5 * (a[0].x() + a[1].x());
    double ymin = a[0].y(), ymax = a[0].y();
    for (const auto& p : a) {
      ymin = std::min(ymin, p.y());
      ymax = std::max(ymax, p.y());
    }
    robot.home_mm = Eigen::Vector2d(x, 0.5 * (ymin + ymax));
  }
  // Home must lie strictly inside the anchor polygon, or no cable geometry exists there.
  const double orient = signed_area2(a) > 0 ? 1.0 : -1.0;
  for (int i = 0; i < kCables; ++i) {
    const Eigen::Vector2d e = a[(i + 1) % kCables] - a[i];
    const Eigen::Vector2d q = *robot.home_mm - a[i];
    if (orient * (e.x() * q.y() - e.y() * q.x()) <= 0) {
      throw ConfigError(file + ": robot.home_mm: home (" + std::to_string(robot.home_mm->x()) + ", " +
                        std::to_string(robot.home_mm->y()) + ") mm lies outside the anchor polygon");
    }
  }
  if (!drives.effective_diameter_mm) {
    const double d = drives.drum_diameter_mm + drives.cable_diameter_mm;
    drives.effective_diameter_mm = std::array<double, kCables>{d, d, d, d};
  }
}

}  // namespace cdpr
