// Shared by the config tests: the smallest valid config, and the one-line message a config
// text gives (every error class is asserted by its exact message).
#pragma once

#include <string>

#include "cdpr/config/config.hpp"

namespace cdpr::test {

inline const std::string kMinimalConfig = "robot:\n  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]\n";

/// The ConfigError message for `yaml` (named `name` in messages), or "" when it parses.
inline std::string config_error(const std::string& yaml, const std::string& name) {
  try {
    parse_config(yaml, name);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace cdpr::test
