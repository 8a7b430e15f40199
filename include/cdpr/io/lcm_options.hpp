// The `lcm:` config section (the daemon's bus, io/lcm_bus.hpp). Start-up code only.
#pragma once

#include <string>

namespace cdpr {

class YamlMap;

struct LcmConfig {
  /// LCM provider URL; ttl=0 keeps multicast on this host. Overridden by --lcm-url, then by
  /// the LCM_DEFAULT_URL environment variable.
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  /// CDPR_IMAGE (a downscaled JPEG of the latest measured frame, for `cdpr view`) per second;
  /// 0 = not published. Encoded on its own low-priority thread, off the frame path.
  double image_rate_hz = 5.0;
};

void parse_lcm_section(YamlMap& m, LcmConfig& out);

}  // namespace cdpr
