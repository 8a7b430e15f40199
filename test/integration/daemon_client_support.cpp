#include "daemon_client_support.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include "cdpr/control/path.hpp"
#include "cdpr/control/path_error.hpp"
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
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (run(cdpr_exe() + " ctl --lcm-url '" + url + "' --timeout-s 1 status").exit_code == 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

std::vector<Eigen::Vector2d> recorded_points(const std::string& csv_path) {
  std::ifstream in(csv_path);
  std::string line;
  std::getline(in, line);  // header: t_s,frame_t_s,measured_valid,x_mm,y_mm,...
  std::vector<Eigen::Vector2d> pts;
  while (std::getline(in, line)) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    if (cols.size() < 5 || (cols[2] != "1" && cols[2] != "true")) continue;
    pts.emplace_back(std::stod(cols[3]), std::stod(cols[4]));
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
