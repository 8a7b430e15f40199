// What the integration tests do as a user would: `cdpr ctl` commands against a running daemon
// (JSON result parsed), recorded camera measurements read back, path errors measured.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace cdpr::test {

struct CtlResult {
  int exit_code = -1;
  nlohmann::json ack;  ///< the JSON line `cdpr ctl` printed (null if none)
  std::string err;
};

/// `cdpr ctl --lcm-url URL ARGS` (ARGS as one shell string).
CtlResult ctl(const std::string& url, const std::string& args);

/// Waits until the daemon answers `cdpr ctl status` (true) or timeout_s passes.
bool wait_for_daemon(const std::string& url, double timeout_s);

/// The camera-measured effector positions of a `--record` CSV (rows with measured_valid).
std::vector<Eigen::Vector2d> recorded_points(const std::string& csv_path);
/// The simulator's true poses of the same frames (the rows that have them).
std::vector<Eigen::Vector2d> recorded_true_points(const std::string& csv_path);

struct PathErrors {
  int points = 0;
  double rms_mm = 0;
  double max_mm = 0;
};
/// Distance of the points to a circle / square path (control/path.hpp shapes).
PathErrors circle_errors(const std::vector<Eigen::Vector2d>& points, Eigen::Vector2d center_mm, double radius_mm);
PathErrors square_errors(const std::vector<Eigen::Vector2d>& points, Eigen::Vector2d center_mm, double side_mm);

}  // namespace cdpr::test
