// docs/configuration.md against config/default.yaml and the program's strict config reader, so
// the reference and the file cannot drift apart: every key of default.yaml is documented, every
// documented key is one the reader accepts, and every documented default is the value
// default.yaml holds and a value the reader accepts (type and range).
//
// The reader is reached through the `cdpr` program (`cdpr kinematics --config F ik X Y` loads the
// whole config strictly), not through its C++ API, so this test checks what a user gets however
// the config code is arranged inside.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

/// One row of a key table: `| \`key.path\` | type | unit | default | range | meaning |`.
struct DocumentedKey {
  std::string path;
  int line = 0;
  /// A YAML value the reader must accept for this key: the default cell's value when the cell
  /// starts with one in backticks (then also default.yaml's value), or its example ("e.g. `0`").
  std::optional<std::string> value_yaml;
  bool value_is_default = false;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split_cells(const std::string& row) {
  std::vector<std::string> cells;
  std::string cell;
  for (std::size_t i = 1; i < row.size(); ++i) {  // row starts with '|'
    if (row[i] == '|') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell.push_back(row[i]);
    }
  }
  return cells;
}

/// The key rows of a configuration reference in Markdown (tables whose first cell is a
/// backticked key path; the header row and prose are skipped).
std::vector<DocumentedKey> parse_reference(const std::string& markdown) {
  static const std::regex key_cell(R"(^ `([A-Za-z0-9_.\[\]]+)` $)");
  static const std::regex default_value(R"(^ `([^`]*)`)");
  static const std::regex example_value(R"(e\.g\. `([^`]*)`)");
  std::vector<DocumentedKey> keys;
  std::istringstream in(markdown);
  std::string row;
  for (int line = 1; std::getline(in, row); ++line) {
    if (row.rfind("| `", 0) != 0) continue;
    const auto cells = split_cells(row);
    std::smatch m;
    if (cells.size() < 6 || !std::regex_match(cells[0], m, key_cell)) continue;
    DocumentedKey k{m[1].str(), line, std::nullopt, false};
    if (std::regex_search(cells[3], m, default_value)) {
      k.value_yaml = m[1].str();
      k.value_is_default = true;
    } else if (std::regex_search(cells[3], m, example_value)) {
      k.value_yaml = m[1].str();
    }
    keys.push_back(k);
  }
  return keys;
}

/// Every node path of a YAML document: maps by `parent.key`, the maps inside a list by
/// `parent[].key`. `leaves` gets the paths with nothing documented below them (scalars, lists
/// of values, null, empty maps).
void collect_paths(const YAML::Node& n, const std::string& path, std::set<std::string>& all,
                   std::set<std::string>& leaves) {
  if (!path.empty()) all.insert(path);
  if (n.IsMap() && n.size() > 0) {
    for (const auto& kv : n) {
      const std::string key = kv.first.as<std::string>();
      collect_paths(kv.second, path.empty() ? key : path + "." + key, all, leaves);
    }
    return;
  }
  if (n.IsSequence() && n.size() > 0 && n[0].IsMap()) {
    for (const auto& item : n) collect_paths(item, path + "[]", all, leaves);
    all.insert(path);
    return;
  }
  leaves.insert(path);
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  return parts;
}

/// The node at a dotted path (no list items), or an undefined node.
YAML::Node find(const YAML::Node& root, const std::string& path) {
  YAML::Node n = root;
  for (const auto& p : split_path(path)) {
    const YAML::Node& cn = n;  // const: looking a key up must not add it
    if (!cn.IsMap() || !cn[p]) return YAML::Node(YAML::NodeType::Undefined);
    n.reset(cn[p]);  // rebinds (operator= would overwrite the node n refers to)
  }
  return n;
}

/// Sets the dotted path `parts[i...]` below `node` to `value`, creating the maps on the way.
void set_path(YAML::Node node, const std::vector<std::string>& parts, std::size_t i, const YAML::Node& value) {
  if (i + 1 == parts.size()) {
    node[parts[i]] = value;
    return;
  }
  if (!node[parts[i]].IsMap()) node[parts[i]] = YAML::Node(YAML::NodeType::Map);
  set_path(node[parts[i]], parts, i + 1, value);
}

void set_path(YAML::Node root, const std::string& path, const YAML::Node& value) {
  set_path(root, split_path(path), 0, value);
}

/// YAML values compared as a reader sees them: numbers by value (2 = 2.0), the rest as text.
bool same_value(const YAML::Node& a, const YAML::Node& b) {
  if (a.Type() != b.Type()) return false;
  if (a.IsSequence() || a.IsMap()) {
    if (a.size() != b.size()) return false;
    if (a.IsSequence()) {
      for (std::size_t i = 0; i < a.size(); ++i) {
        if (!same_value(a[i], b[i])) return false;
      }
      return true;
    }
    for (const auto& kv : a) {
      const YAML::Node other = b[kv.first.as<std::string>()];
      if (!other || !same_value(kv.second, other)) return false;
    }
    return true;
  }
  if (!a.IsScalar()) return true;  // both null
  char* end_a = nullptr;
  char* end_b = nullptr;
  const std::string sa = a.Scalar(), sb = b.Scalar();
  const double da = std::strtod(sa.c_str(), &end_a), db = std::strtod(sb.c_str(), &end_b);
  if (!sa.empty() && !sb.empty() && *end_a == '\0' && *end_b == '\0') return da == db;
  return sa == sb;
}

const std::string kDefaultYaml = std::string(CDPR_SOURCE_DIR) + "/config/default.yaml";
const std::string kReference = std::string(CDPR_SOURCE_DIR) + "/docs/configuration.md";

struct Fixture {
  YAML::Node defaults = YAML::LoadFile(kDefaultYaml);
  std::vector<DocumentedKey> documented = parse_reference(slurp(kReference));
  std::set<std::string> all, leaves;
  Fixture() { collect_paths(defaults, "", all, leaves); }
};

TEST(ConfigDocs, ReferenceParsesIntoKeyRows) {
  const Fixture f;
  // A change of the table layout that the parser no longer reads must fail here, not pass empty.
  ASSERT_GT(f.documented.size(), 100u) << kReference;
  std::set<std::string> seen;
  for (const auto& k : f.documented) {
    EXPECT_TRUE(seen.insert(k.path).second) << "configuration.md:" << k.line << ": " << k.path << " documented twice";
  }
}

TEST(ConfigDocs, EveryDefaultYamlKeyIsDocumented) {
  const Fixture f;
  std::set<std::string> documented;
  for (const auto& k : f.documented) documented.insert(k.path);
  for (const auto& leaf : f.leaves) {
    EXPECT_TRUE(documented.count(leaf)) << "config/default.yaml key " << leaf << " is missing from docs/configuration.md";
  }
}

TEST(ConfigDocs, DocumentedDefaultsMatchDefaultYaml) {
  const Fixture f;
  for (const auto& k : f.documented) {
    if (!k.value_is_default || k.path.find("[]") != std::string::npos) continue;
    const YAML::Node in_file = find(f.defaults, k.path);
    if (!in_file) continue;  // documented only (the reader's default): checked by the reader below
    EXPECT_TRUE(same_value(YAML::Load(*k.value_yaml), in_file))
        << "configuration.md:" << k.line << ": " << k.path << " default `" << *k.value_yaml
        << "` but config/default.yaml has " << YAML::Dump(in_file);
  }
}

TEST(ConfigDocs, EveryDocumentedKeyIsAcceptedByTheStrictReader) {
  const Fixture f;
  YAML::Node config = YAML::Clone(f.defaults);
  for (const auto& k : f.documented) {
    if (k.path.find("[]") != std::string::npos) {
      // List items have no default of their own: default.yaml's list must show the key.
      EXPECT_TRUE(f.all.count(k.path)) << "configuration.md:" << k.line << ": " << k.path
                                       << " is not in config/default.yaml's list";
      continue;
    }
    if (k.value_yaml) {
      set_path(config, k.path, YAML::Load(*k.value_yaml));
    } else {
      EXPECT_TRUE(f.all.count(k.path)) << "configuration.md:" << k.line << ": " << k.path
                                       << " has no default value to check and is not in config/default.yaml";
    }
  }
  const std::string path = testing::TempDir() + "/config_docs_all_keys.yaml";
  std::ofstream(path) << YAML::Dump(config) << "\n";
  // The strict reader names the first key it does not know, or whose value is out of range.
  const RunResult r = run(cdpr_exe() + " kinematics --config " + path + " ik 470 450");
  EXPECT_EQ(r.exit_code, 0) << "the documented keys at their documented defaults are refused: " << r.err;
}

TEST(ConfigDocs, AnUnknownKeyIsRefusedSoTheCheckAboveCanFail) {
  const Fixture f;
  YAML::Node config = YAML::Clone(f.defaults);
  set_path(config, "servo.no_such_key_mm", YAML::Load("1"));
  const std::string path = testing::TempDir() + "/config_docs_unknown_key.yaml";
  std::ofstream(path) << YAML::Dump(config) << "\n";
  const RunResult r = run(cdpr_exe() + " kinematics --config " + path + " ik 470 450");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("servo.no_such_key_mm"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace cdpr::test
