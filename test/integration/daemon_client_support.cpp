#include "daemon_client_support.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "cdpr/control/path.hpp"
#include "cdpr/control/path_error.hpp"
#include "cdpr/io/command_client.hpp"
#include "run_program.hpp"

namespace cdpr::test {

CtlResult ctl(const std::string& url, const std::string& args) {
  const RunResult r = run(cdpr_exe() + " ctl --lcm-url '" + url + "' " + args);
  CtlResult out;
  out.exit_code = r.exit_code;
  out.err = r.err;
  std::istringstream lines(r.out);
  std::string line;
  while (std::getline(lines, line)) {
    if (!line.empty() && line.front() == '{') out.ack = nlohmann::json::parse(line, nullptr, false);
  }
  return out;
}

bool wait_for_daemon(const std::string& url, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s * test_time_scale());
  while (std::chrono::steady_clock::now() < end) {
    if (run(cdpr_exe() + " ctl --lcm-url '" + url + "' --timeout-s 1 status").exit_code == 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

namespace {

std::vector<io::RecordRow> record_rows(const std::string& csv_path) {
  auto rows = io::read_record_csv(csv_path);
  EXPECT_TRUE(rows) << rows.error().message;
  return rows ? std::move(*rows) : std::vector<io::RecordRow>{};
}

}  // namespace

std::vector<Eigen::Vector2d> recorded_points(const std::string& csv_path) {
  std::vector<Eigen::Vector2d> pts;
  for (const io::RecordRow& r : record_rows(csv_path)) {
    if (r.measured_valid) pts.emplace_back(r.x_mm, r.y_mm);
  }
  return pts;
}

std::vector<Eigen::Vector2d> recorded_true_points(const std::string& csv_path) {
  std::vector<Eigen::Vector2d> pts;
  for (const io::RecordRow& r : record_rows(csv_path)) {
    if (r.measured_valid && r.true_valid) pts.emplace_back(r.true_x_mm, r.true_y_mm);
  }
  return pts;
}

namespace {
PathErrors errors_to(const control::Path& path, const std::vector<Eigen::Vector2d>& points) {
  const control::PathErrorStats st = control::path_error(path, points);
  return PathErrors{static_cast<int>(st.count), st.rms_mm, st.max_mm};
}
}  // namespace

PathErrors circle_errors(const std::vector<Eigen::Vector2d>& points, Eigen::Vector2d center_mm, double radius_mm) {
  return errors_to(*control::make_circle(center_mm, radius_mm), points);
}

PathErrors square_errors(const std::vector<Eigen::Vector2d>& points, Eigen::Vector2d center_mm, double side_mm) {
  return errors_to(*control::make_square(center_mm, side_mm), points);
}

}  // namespace cdpr::test
