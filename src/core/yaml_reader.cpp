#include "cdpr/core/yaml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace cdpr {

namespace {
std::string scalar_text(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  if (n.IsNull()) return "null";
  return "nothing";
}
std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

YAML::Node load_yaml_file(const std::string& path) {
  std::error_code ec;
  // An ifstream opens a directory fine and only fails on the first read, deep inside yaml-cpp.
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": is a directory, not a config file");
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open file");
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  } catch (const std::exception& e) {  // a read error (EIO, a FIFO that closed) from the stream
    throw ConfigError(path + ": cannot read file: " + e.what());
  }
}

YamlMap::YamlMap(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  if (node_.IsNull() || !node_.IsDefined()) {
    node_ = YAML::Node(YAML::NodeType::Map);
  } else if (!node_.IsMap()) {
    fail_here("expected a map of keys, got " + scalar_text(node_));
  }
}

std::string YamlMap::key_path(std::string_view key) const {
  if (path_.empty()) return std::string(key);
  return path_ + "." + std::string(key);
}

int YamlMap::line() const { return node_.Mark().line >= 0 ? node_.Mark().line + 1 : 1; }

void YamlMap::fail(std::string_view key, const std::string& what) const {
  int line_no = line();
  for (const auto& kv : node_) {
    if (kv.first.Scalar() == key) {
      const YAML::Mark m = kv.second.Mark().line >= 0 ? kv.second.Mark() : kv.first.Mark();
      line_no = m.line + 1;
      break;
    }
  }
  throw ConfigError(file_ + ":" + std::to_string(line_no) + ": " + key_path(key) + ": " + what);
}

void YamlMap::fail_here(const std::string& what) const {
  throw ConfigError(file_ + ":" + std::to_string(line()) + ": " + (path_.empty() ? "(top level)" : path_) +
                    ": " + what);
}

bool YamlMap::has(std::string_view key) const {
  for (const auto& kv : node_) {
    if (kv.first.Scalar() == key) return true;
  }
  return false;
}

bool YamlMap::is_null(std::string_view key) const {
  for (const auto& kv : node_) {
    if (kv.first.Scalar() == key) return kv.second.IsNull();
  }
  return false;
}

YAML::Node YamlMap::take(std::string_view key) {
  for (const auto& kv : node_) {
    if (kv.first.Scalar() == key) {
      used_.emplace_back(key);
      return kv.second;
    }
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

YAML::Node YamlMap::raw(std::string_view key) { return take(key); }

std::optional<YamlMap> YamlMap::map(std::string_view key) {
  YAML::Node n = take(key);
  if (!n.IsDefined() || n.IsNull()) return std::nullopt;
  if (!n.IsMap()) fail(key, "expected a map of keys, got " + scalar_text(n));
  return YamlMap(n, file_, key_path(key));
}

std::vector<YamlMap> YamlMap::map_list(std::string_view key) {
  YAML::Node n = take(key);
  std::vector<YamlMap> out;
  if (!n.IsDefined() || n.IsNull()) return out;
  if (!n.IsSequence()) fail(key, "expected a list, got " + scalar_text(n));
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) fail(key, "element " + std::to_string(i) + ": expected a map of keys");
    out.emplace_back(n[i], file_, key_path(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

void YamlMap::finish() const {
  for (const auto& kv : node_) {
    const std::string k = kv.first.Scalar();
    if (std::find(used_.begin(), used_.end(), k) == used_.end()) {
      throw ConfigError(file_ + ":" + std::to_string(kv.first.Mark().line + 1) + ": " + key_path(k) +
                        ": unknown key");
    }
  }
}

namespace yaml_detail {

void Where::fail(const std::string& what) const {
  const int line_no = node.Mark().line >= 0 ? node.Mark().line + 1 : map->line();
  throw ConfigError(map->file() + ":" + std::to_string(line_no) + ": " + map->key_path(key) + ": " + what);
}

static void check_range(const Where& w, double v, Range r) {
  if (!std::isfinite(v)) w.fail("value must be finite");
  if (v < r.min || v > r.max) {
    w.fail("value " + format_number(v) + " is out of range [" + format_number(r.min) + ", " +
           format_number(r.max) + "]");
  }
}

void decode(const Where& w, bool& out, Range) {
  if (!w.node.IsScalar()) w.fail("expected true or false, got " + scalar_text(w.node));
  const std::string& s = w.node.Scalar();
  if (s == "true") {
    out = true;
  } else if (s == "false") {
    out = false;
  } else {
    w.fail("expected true or false, got " + scalar_text(w.node));
  }
}

void decode(const Where& w, int& out, Range r) {
  if (!w.node.IsScalar()) w.fail("expected an integer, got " + scalar_text(w.node));
  const std::string& s = w.node.Scalar();
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(s, &used, 10);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != s.size()) w.fail("expected an integer, got " + scalar_text(w.node));
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    w.fail("integer " + s + " is too large");
  }
  check_range(w, static_cast<double>(v), r);
  out = static_cast<int>(v);
}

void decode(const Where& w, double& out, Range r) {
  if (!w.node.IsScalar()) w.fail("expected a number, got " + scalar_text(w.node));
  const std::string& s = w.node.Scalar();
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != s.size()) w.fail("expected a number, got " + scalar_text(w.node));
  check_range(w, v, r);
  out = v;
}

void decode(const Where& w, std::string& out, Range) {
  if (!w.node.IsScalar()) w.fail("expected a string, got " + scalar_text(w.node));
  out = w.node.Scalar();
}

void decode(const Where& w, Eigen::Vector2d& out, Range r) {
  std::array<double, 2> a{};
  decode(w, a, r);
  out = Eigen::Vector2d(a[0], a[1]);
}

}  // namespace yaml_detail
}  // namespace cdpr
