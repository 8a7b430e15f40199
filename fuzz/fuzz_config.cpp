// Fuzz target: any bytes as a config file must give a Config or a ConfigError, nothing else
// (no crash, no other exception, no hang).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cdpr/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)cdpr::parse_config(text, "fuzz.yaml", "/nonexistent");
  } catch (const cdpr::ConfigError&) {
  }
  return 0;
}
