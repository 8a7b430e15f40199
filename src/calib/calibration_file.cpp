#include "cdpr/calib/calibration_file.hpp"

#include <cmath>
#include <cstring>
#include <fmt/format.h>

namespace cdpr::calib {

namespace {

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out + "\"";
}

std::string list(const std::array<double, kCables>& v) {
  return fmt::format("[{}, {}, {}, {}]", v[0], v[1], v[2], v[3]);
}

std::string points(const std::array<Eigen::Vector2d, kCables>& v) {
  std::string s = "[";
  for (int i = 0; i < kCables; ++i) s += fmt::format("{}[{}, {}]", i ? ", " : "", v[i].x(), v[i].y());
  return s + "]";
}

bool all_finite(const GeometryCalibration& c) {
  bool ok = std::isfinite(c.rms_mm) && std::isfinite(c.max_residual_mm) && std::isfinite(c.robot.pulley_radius_mm);
  for (int i = 0; i < kCables; ++i) {
    ok = ok && c.robot.anchors_mm[i].allFinite() && c.sigma->anchors_mm[i].allFinite();
    ok = ok && std::isfinite((*c.drives.effective_diameter_mm)[i]) && std::isfinite((*c.drives.length_at_zero_steps_mm)[i]);
    ok = ok && std::isfinite(c.sigma->effective_diameter_mm[i]) && std::isfinite(c.sigma->length_at_zero_steps_mm[i]);
  }
  return ok;
}

}  // namespace

Result<std::string> format_calibration_yaml(const GeometryCalibration& c) {
  if (!c.sigma) return fail("no calibration written: the parameters have no 1-sigma (" + c.message + ")");
  if (!c.drives.effective_diameter_mm || !c.drives.length_at_zero_steps_mm) return fail("no calibration: estimates missing");
  if (!all_finite(c)) return fail("no calibration written: non-finite estimate");
  std::string y;
  y += "# cdpr-servo geometry calibration (cdpr calibrate geometry). Point a config's calibration_file\n";
  y += "# here: its robot/drives values override the config's. sigma: 1-sigma of each value, same keys.\n";
  y += "robot:\n";
  y += "  anchors_mm: " + points(c.robot.anchors_mm) + "\n";
  if (c.sigma->pulley_radius_mm) y += fmt::format("  pulley_radius_mm: {}\n", c.robot.pulley_radius_mm);
  y += "drives:\n";
  y += "  effective_diameter_mm: " + list(*c.drives.effective_diameter_mm) + "\n";
  y += "  length_at_zero_steps_mm: " + list(*c.drives.length_at_zero_steps_mm) + "\n";
  y += "sigma:\n  robot:\n";
  y += "    anchors_mm: " + points(c.sigma->anchors_mm) + "\n";
  if (c.sigma->pulley_radius_mm) y += fmt::format("    pulley_radius_mm: {}\n", *c.sigma->pulley_radius_mm);
  y += "  drives:\n";
  y += "    effective_diameter_mm: " + list(c.sigma->effective_diameter_mm) + "\n";
  y += "    length_at_zero_steps_mm: " + list(c.sigma->length_at_zero_steps_mm) + "\n";
  y += "fit:\n";
  y += fmt::format("  usable: {}\n", c.usable);
  y += "  mode: " + c.mode + "\n";
  y += "  reasons: [";
  for (std::size_t i = 0; i < c.reasons.size(); ++i) y += (i ? ", " : "") + quoted(c.reasons[i]);
  y += "]\n";
  y += fmt::format("  rms_mm: {}\n  max_residual_mm: {}\n", c.rms_mm, c.max_residual_mm);
  y += fmt::format("  cable_rms_mm: {}\n  camera_rms_mm: {}\n", c.cable_rms_mm, c.camera_rms_mm);
  y += "  rejected_rows: [";
  for (std::size_t i = 0; i < c.rejected_rows.size(); ++i) y += fmt::format("{}{}", i ? ", " : "", c.rejected_rows[i]);
  y += "]\n";
  y += fmt::format("  samples: {}\n  total_samples: {}\n", c.samples, c.total_samples);
  y += "  termination: " + quoted(c.termination) + "\n";
  y += "  undetermined: [";
  for (std::size_t i = 0; i < c.undetermined.size(); ++i) y += (i ? ", " : "") + quoted(c.undetermined[i]);
  y += "]\n";
  return y;
}

}  // namespace cdpr::calib
