// Polyline CSV files: header `x_mm,y_mm`, one point per row; errors name file, line and column.
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>

#include "cdpr/control/path.hpp"

namespace cdpr::control {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Parses a whole field as a finite double; false on anything else (empty, trailing text, nan, inf).
bool parse_number(std::string_view field, double& out) {
  if (field.empty()) return false;
  if (field.front() == '+') field.remove_prefix(1);
  const char* end = field.data() + field.size();
  const auto r = std::from_chars(field.data(), end, out);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(out);
}

std::string shown(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string t(s.substr(0, kMax));
  if (s.size() > kMax) t += "...";
  return "'" + t + "'";
}

}  // namespace

Result<std::vector<Eigen::Vector2d>> parse_polyline_csv(const std::string& text, const std::string& name) {
  static constexpr const char* kColumns[2] = {"x_mm", "y_mm"};
  std::vector<Eigen::Vector2d> points;
  bool header_seen = false;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        std::string_view(text).substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    const std::string_view line = trim(raw);
    if (line.empty()) continue;
    if (line.find('\0') != std::string_view::npos) return fail(where + "binary data (NUL byte) in a CSV file");
    // Split on commas.
    std::vector<std::string_view> fields;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      fields.push_back(
          trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (!header_seen) {
      if (fields.size() != 2 || fields[0] != kColumns[0] || fields[1] != kColumns[1]) {
        return fail(where + "expected the header 'x_mm,y_mm', got " + shown(line));
      }
      header_seen = true;
      continue;
    }
    if (fields.size() != 2) {
      return fail(where + "expected 2 columns (x_mm,y_mm), got " + std::to_string(fields.size()));
    }
    Eigen::Vector2d p;
    for (int c = 0; c < 2; ++c) {
      if (!parse_number(fields[static_cast<std::size_t>(c)], p[c])) {
        return fail(where + "column " + kColumns[c] + ": expected a finite number, got " +
                    shown(fields[static_cast<std::size_t>(c)]));
      }
    }
    points.push_back(p);
  }
  if (!header_seen) return fail(name + ": empty file, expected the header 'x_mm,y_mm'");
  if (points.empty()) return fail(name + ": no points after the header");
  return points;
}

Result<std::vector<Eigen::Vector2d>> read_polyline_csv(const std::string& file) {
  // Paths are a few thousand points; a huge file is a mistake (wrong file), not a path.
  constexpr std::uintmax_t kMaxBytes = 64u << 20;
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) return fail(file + ": is a directory, expected a CSV file");
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (!ec && size > kMaxBytes) return fail(file + ": file too large for a path (" + std::to_string(size) + " bytes)");
  std::ifstream in(file, std::ios::binary);
  if (!in) return fail(file + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return fail(file + ": read error");
  return parse_polyline_csv(ss.str(), file);
}

}  // namespace cdpr::control
