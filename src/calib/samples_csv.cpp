#include <array>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <sstream>

#include "cdpr/calib/samples.hpp"

namespace cdpr::calib {

namespace {

constexpr std::array<const char*, 9> kColumns{"steps_1", "steps_2",    "steps_3",    "steps_4",    "x_mm",
                                              "y_mm",    "sigma_x_mm", "sigma_y_mm", "cable_states"};
constexpr int kStatesColumn = 8;
constexpr int kRequiredColumns = 6;
using ColumnIndex = std::array<int, kColumns.size()>;

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

/// Where each known column is (-1: absent), from the header line.
Result<ColumnIndex> column_index(const std::vector<std::string>& header, const std::string& name, int header_line) {
  ColumnIndex index{};
  index.fill(-1);
  for (std::size_t c = 0; c < header.size(); ++c) {
    bool known = false;
    for (std::size_t k = 0; k < kColumns.size(); ++k) {
      if (header[c] != kColumns[k]) continue;
      if (index[k] >= 0) return fail(fmt::format("{}:{}: column {} appears twice", name, header_line, header[c]));
      index[k] = static_cast<int>(c);
      known = true;
    }
    if (!known) return fail(fmt::format("{}:{}: unknown column '{}'", name, header_line, header[c]));
  }
  for (int k = 0; k < kRequiredColumns; ++k) {
    if (index[k] < 0) return fail(fmt::format("{}:{}: missing column {}", name, header_line, kColumns[k]));
  }
  if ((index[6] < 0) != (index[7] < 0)) {
    return fail(fmt::format("{}:{}: sigma_x_mm and sigma_y_mm must come together", name, header_line));
  }
  return index;
}

/// One data row (`row` counts data rows from 0, `line_no` is the file's line).
Result<CalibrationSample> parse_row(const std::vector<std::string>& cells, const ColumnIndex& index,
                                    const std::string& name, int line_no, int row) {
  auto where = [&](int k) { return fmt::format("{}:{}: row {}, column {}", name, line_no, row, kColumns[k]); };
  CalibrationSample s;
  for (int k = 0; k < kCables; ++k) {
    const std::string& c = cells[index[k]];
    std::int64_t v = 0;
    const auto [p, ec] = std::from_chars(c.data(), c.data() + c.size(), v);
    if (c.empty()) return fail(where(k) + ": empty (motor steps are required)");
    if (ec != std::errc() || p != c.data() + c.size()) {
      return fail(where(k) + ": expected an integer number of steps, got '" + c + "'");
    }
    s.steps[k] = v;
  }
  auto number = [&](int k, double& out) -> Result<bool> {
    if (index[k] < 0) return false;
    const std::string& c = cells[index[k]];
    if (c.empty()) return false;
    const auto [p, ec] = std::from_chars(c.data(), c.data() + c.size(), out);
    // from_chars reads "nan" and "inf": refused explicitly, they are not measurements.
    if (ec != std::errc() || p != c.data() + c.size()) return fail(where(k) + ": expected a number, got '" + c + "'");
    if (!std::isfinite(out)) return fail(where(k) + ": not a finite number ('" + c + "')");
    return true;
  };
  double v[4] = {0, 0, 0, 0};
  bool present[4] = {false, false, false, false};
  for (int k = 0; k < 4; ++k) {
    auto r = number(4 + k, v[k]);
    if (!r) return std::unexpected(r.error());
    present[k] = *r;
  }
  if (present[0] != present[1]) {
    return fail(where(present[0] ? 5 : 4) + ": empty while the other coordinate is given (leave both empty)");
  }
  if (present[2] != present[3]) return fail(where(present[2] ? 7 : 6) + ": empty while the other sigma is given");
  if (present[2] && !present[0]) return fail(where(6) + ": a sigma without a camera position");
  if (present[0]) s.camera_mm = Eigen::Vector2d(v[0], v[1]);
  if (present[2]) {
    for (int k = 2; k < 4; ++k) {
      if (v[k] <= 0) return fail(where(4 + k) + ": a sigma must be positive");
    }
    s.camera_sigma_mm = Eigen::Vector2d(v[2], v[3]);
  }
  if (index[kStatesColumn] >= 0 && !cells[index[kStatesColumn]].empty()) {
    // One letter per cable, what the recorder knew: u unknown, t taut, s slack (e.g. "ttss").
    const std::string& c = cells[index[kStatesColumn]];
    if (c.size() != kCables) return fail(where(kStatesColumn) + ": expected 4 letters u/t/s, got '" + c + "'");
    for (std::size_t i = 0; i < kCables; ++i) {
      switch (c[i]) {
        case 'u': s.cable_state[i] = CableState::unknown; break;
        case 't': s.cable_state[i] = CableState::taut; break;
        case 's': s.cable_state[i] = CableState::slack; break;
        default: return fail(where(kStatesColumn) + ": expected 4 letters u/t/s, got '" + c + "'");
      }
    }
  }
  return s;
}

}  // namespace

Result<std::vector<CalibrationSample>> parse_samples_csv(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  // The header, skipping blank lines and '#' comments.
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    header = split(t);
    break;
  }
  if (header.empty()) return fail(name + ": no header line (expected steps_1,steps_2,steps_3,steps_4,x_mm,y_mm)");
  const int header_line = line_no;
  auto columns = column_index(header, name, header_line);
  if (!columns) return std::unexpected(columns.error());
  const ColumnIndex& index = *columns;

  std::vector<CalibrationSample> samples;
  int row = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const std::vector<std::string> cells = split(t);
    if (cells.size() != header.size()) {
      return fail(fmt::format("{}:{}: row {}: {} fields, the header has {}", name, line_no, row, cells.size(),
                              header.size()));
    }
    auto sample = parse_row(cells, index, name, line_no, row);
    if (!sample) return std::unexpected(sample.error());
    samples.push_back(*sample);
    ++row;
  }
  if (samples.empty()) return fail(name + ": no data rows after the header");
  return samples;
}

Result<std::vector<CalibrationSample>> read_samples_csv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(path + ": cannot open samples file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return fail(path + ": read error");
  return parse_samples_csv(ss.str(), path);
}

std::string format_samples_csv(const std::vector<CalibrationSample>& samples) {
  bool sigmas = false;
  for (const auto& s : samples) sigmas = sigmas || s.camera_sigma_mm.has_value();
  bool states = false;
  for (const auto& s : samples) {
    for (CableState c : s.cable_state) states = states || c != CableState::unknown;
  }
  std::string out = "steps_1,steps_2,steps_3,steps_4,x_mm,y_mm";
  if (sigmas) out += ",sigma_x_mm,sigma_y_mm";
  out += states ? ",cable_states\n" : "\n";
  for (const auto& s : samples) {
    out += fmt::format("{},{},{},{},", s.steps[0], s.steps[1], s.steps[2], s.steps[3]);
    out += s.camera_mm ? fmt::format("{},{}", s.camera_mm->x(), s.camera_mm->y()) : std::string(",");
    if (sigmas) {
      out += s.camera_sigma_mm ? fmt::format(",{},{}", s.camera_sigma_mm->x(), s.camera_sigma_mm->y())
                               : std::string(",,");
    }
    if (states) {
      out += ',';
      for (CableState c : s.cable_state) out += c == CableState::taut ? 't' : c == CableState::slack ? 's' : 'u';
    }
    out += "\n";
  }
  return out;
}

}  // namespace cdpr::calib
