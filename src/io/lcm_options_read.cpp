#include "cdpr/io/lcm_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_lcm_section(YamlMap& m, LcmConfig& out) {
  if (m.read("url", out.url)) {
    // LCM's own URL grammar is provider://network?options; anything else fails late and obscurely.
    const auto sep = out.url.find("://");
    if (sep == std::string::npos || sep == 0) {
      m.fail("url", "expected an LCM URL such as udpm://239.255.76.67:7667?ttl=0, got '" + out.url + "'");
    }
    const std::string provider = out.url.substr(0, sep);
    if (provider != "udpm" && provider != "memq" && provider != "file" && provider != "tcpq") {
      m.fail("url", "unknown LCM provider '" + provider + "' (expected udpm, memq, file or tcpq)");
    }
  }
  m.read("image_rate_hz", out.image_rate_hz, Range{0, 30});
  m.finish();
}

}  // namespace cdpr
