#include "scan_inputs.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace cdpr::cli {

std::string read_text_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw UsageError("cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

GrayImage read_gray(const std::string& path) {
  std::error_code ec;
  // Checked first: OpenCV would print its own warning line for a missing file.
  if (!std::filesystem::is_regular_file(path, ec)) throw UsageError("cannot read image " + path + ": no such file");
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw UsageError("cannot read image " + path);
  GrayImage g;
  g.width = m.cols;
  g.height = m.rows;
  g.px.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
  for (int y = 0; y < m.rows; ++y) std::copy(m.ptr<std::uint8_t>(y), m.ptr<std::uint8_t>(y) + m.cols, g.px.begin() + y * m.cols);
  return g;
}

scan::PlaneCalibration read_plane(const std::string& path) {
  auto p = scan::parse_plane_yaml(read_text_file(path));
  if (!p) throw UsageError(path + ": " + p.error().message);
  return *p;
}

std::vector<PlannedImage> match_plan(const std::string& plan_path, const std::vector<std::string>& images) {
  auto plan = scan::parse_plan_csv(read_text_file(plan_path));
  if (!plan) throw UsageError(plan_path + ": " + plan.error().message);
  std::map<std::string, std::string> by_name;
  for (const auto& i : images) {
    const std::string name = std::filesystem::path(i).filename().string();
    if (!by_name.emplace(name, i).second) throw UsageError("image " + name + " given twice");
  }
  std::vector<PlannedImage> out;
  for (const auto& e : *plan) {
    const auto it = by_name.find(std::filesystem::path(e.image).filename().string());
    if (it == by_name.end()) throw UsageError(plan_path + ": plan row " + e.image + " has no image among the arguments");
    out.push_back({it->second, e});
    by_name.erase(it);
  }
  if (!by_name.empty()) throw UsageError("image " + by_name.begin()->second + " is not in the plan " + plan_path);
  return out;
}

}  // namespace cdpr::cli
