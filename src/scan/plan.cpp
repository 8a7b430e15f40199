#include "cdpr/scan/plan.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace cdpr::scan {

namespace {

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return {};
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

bool number(const std::string& s, double& v) {
  try {
    std::size_t used = 0;
    v = std::stod(s, &used);
    return used == s.size() && std::isfinite(v);
  } catch (const std::exception&) {
    return false;
  }
}

constexpr const char* kShiftHeader = "image,offset_mm,angle_deg,shift_x_mm,shift_y_mm";

}  // namespace

Result<std::vector<PlanEntry>> parse_plan_csv(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::vector<PlanEntry> out;
  int n = 0;
  bool header = false;
  std::size_t columns = 3;
  while (std::getline(in, line)) {
    ++n;
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      if (line == std::string(kShiftHeader)) {
        columns = 5;
      } else if (line != "image,offset_mm,angle_deg") {
        return fail("plan line " + std::to_string(n) + ": expected the header image,offset_mm,angle_deg");
      }
      header = true;
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(trim(cell));
    PlanEntry e;
    if (f.size() != columns || f[0].empty() || !number(f[1], e.offset_mm) || !number(f[2], e.angle_deg) ||
        (columns == 5 && (!number(f[3], e.shift_x_mm) || !number(f[4], e.shift_y_mm)))) {
      return fail("plan line " + std::to_string(n) + ": expected " + (columns == 5 ? std::string(kShiftHeader) : "image,offset_mm,angle_deg") +
                  " with finite numbers");
    }
    e.image = f[0];
    out.push_back(std::move(e));
  }
  if (!header) return fail("plan: no header line image,offset_mm,angle_deg");
  if (out.empty()) return fail("plan: no images");
  return out;
}

std::string format_plan_csv(const std::vector<PlanEntry>& plan) {
  bool shifted = false;
  for (const auto& e : plan) shifted = shifted || e.shift_x_mm != 0 || e.shift_y_mm != 0;
  std::string s = shifted ? std::string(kShiftHeader) + "\n" : "image,offset_mm,angle_deg\n";
  char buf[96];
  for (const auto& e : plan) {
    if (shifted) {
      std::snprintf(buf, sizeof buf, ",%.6g,%.6g,%.5f,%.5f\n", e.offset_mm, e.angle_deg, e.shift_x_mm, e.shift_y_mm);
    } else {
      std::snprintf(buf, sizeof buf, ",%.6g,%.6g\n", e.offset_mm, e.angle_deg);
    }
    s += e.image + buf;
  }
  return s;
}

std::vector<PlanEntry> regular_plan(int sections, int views, double first_offset_mm, double pitch_mm) {
  std::vector<PlanEntry> p;
  for (int k = 0; k < sections; ++k) {
    for (int j = 0; j < views; ++j) {
      char name[64];
      std::snprintf(name, sizeof name, "scan_%03d_%02d.png", k, j);
      p.push_back({name, first_offset_mm + k * pitch_mm, j * 360.0 / views});
    }
  }
  return p;
}

}  // namespace cdpr::scan
