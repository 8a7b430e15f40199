#include "cdpr/calib/calibration_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fmt/format.h>

#include "cdpr/core/config.hpp"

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

std::string errno_text() { return std::strerror(errno); }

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

Result<void> write_file_atomically(const std::string& path, const std::string& contents) {
  if (path.empty()) return fail("no output path");
  std::string tmpl = path + ".tmp-XXXXXX";
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) return fail(path + ": cannot create a temporary file: " + errno_text());
  auto abandon = [&](const std::string& what) {
    const std::string reason = path + ": " + what + ": " + errno_text();
    ::close(fd);
    ::unlink(tmpl.c_str());
    return fail(reason);
  };
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return abandon("write failed");
    done += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) return abandon("chmod failed");
  if (::fsync(fd) != 0) return abandon("fsync failed");
  if (::close(fd) != 0) {
    ::unlink(tmpl.c_str());
    return fail(path + ": close failed: " + errno_text());
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const std::string reason = path + ": rename failed: " + errno_text();
    ::unlink(tmpl.c_str());
    return fail(reason);
  }
  // The rename is durable only once the folder's entry is on disk.
  const int dir = ::open(directory_of(path).c_str(), O_RDONLY | O_DIRECTORY);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return {};
}

}  // namespace cdpr::calib
