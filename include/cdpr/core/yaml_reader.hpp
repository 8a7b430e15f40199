// Strict reading of YAML maps into plain structs (config and calibration files).
// Every error names the file, the 1-based line and the key path, e.g.
//   config/default.yaml:12: drives.microsteps: expected an integer, got 'sixteen'
// Unknown keys are errors (call finish() once a map has been read). Edge code only: throws
// ConfigError, which the programs turn into a one-line message and exit status 2.
#pragma once

#include <array>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

namespace cdpr {

/// A configuration or calibration file problem; what() is the complete one-line message.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Inclusive numeric bounds for a value (and each element of an array value).
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};

/// Loads a YAML file; a missing file or a syntax error is a ConfigError naming the file/line.
YAML::Node load_yaml_file(const std::string& path);

/// A YAML mapping being read; remembers which keys were used.
class YamlMap {
 public:
  /// `path` is the dotted key path of this map ("" for the document root).
  YamlMap(YAML::Node node, std::string file, std::string path);

  bool has(std::string_view key) const;
  bool is_null(std::string_view key) const;

  /// Reads `key` into `out` if present (else leaves `out` unchanged). Returns whether present.
  template <class T>
  bool read(std::string_view key, T& out, Range range = {});
  /// Like read(), but a missing key is an error.
  template <class T>
  void require(std::string_view key, T& out, Range range = {});

  /// A nested map (error if present but not a map); nullopt if absent or null.
  std::optional<YamlMap> map(std::string_view key);
  /// The elements of a sequence of maps; empty if absent.
  std::vector<YamlMap> map_list(std::string_view key);
  /// Marks the key used and returns its raw node (invalid node if absent).
  YAML::Node raw(std::string_view key);

  /// Throws if a key of this map was never read.
  void finish() const;

  [[noreturn]] void fail(std::string_view key, const std::string& what) const;
  [[noreturn]] void fail_here(const std::string& what) const;

  const std::string& file() const { return file_; }
  std::string key_path(std::string_view key) const;
  int line() const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::vector<std::string> used_;

  YAML::Node take(std::string_view key);
};

namespace yaml_detail {
struct Where {
  const YamlMap* map;
  std::string_view key;
  YAML::Node node;
  [[noreturn]] void fail(const std::string& what) const;
};
void decode(const Where& w, bool& out, Range r);
void decode(const Where& w, int& out, Range r);
void decode(const Where& w, double& out, Range r);
void decode(const Where& w, std::string& out, Range r);
void decode(const Where& w, Eigen::Vector2d& out, Range r);

template <class T, std::size_t N>
void decode(const Where& w, std::array<T, N>& out, Range r) {
  if (!w.node.IsSequence() || w.node.size() != N) {
    w.fail("expected a list of " + std::to_string(N) + " values");
  }
  for (std::size_t i = 0; i < N; ++i) {
    decode(Where{w.map, w.key, w.node[i]}, out[i], r);
  }
}
template <class T>
void decode(const Where& w, std::vector<T>& out, Range r) {
  if (!w.node.IsSequence()) w.fail("expected a list");
  std::vector<T> v(w.node.size());
  for (std::size_t i = 0; i < v.size(); ++i) decode(Where{w.map, w.key, w.node[i]}, v[i], r);
  out = std::move(v);
}
template <class T>
void decode(const Where& w, std::optional<T>& out, Range r) {
  if (w.node.IsNull()) {
    out.reset();
    return;
  }
  T v{};
  decode(w, v, r);
  out = std::move(v);
}
}  // namespace yaml_detail

template <class T>
bool YamlMap::read(std::string_view key, T& out, Range range) {
  YAML::Node n = take(key);
  if (!n.IsDefined()) return false;
  yaml_detail::decode(yaml_detail::Where{this, key, n}, out, range);
  return true;
}

template <class T>
void YamlMap::require(std::string_view key, T& out, Range range) {
  if (!read(key, out, range)) fail(key, "required key is missing");
}

}  // namespace cdpr
