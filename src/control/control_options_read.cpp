#include "cdpr/control/control_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_control_section(YamlMap& m, ControlConfig& out) {
  m.read("loop_rate_hz", out.loop_rate_hz, Range{1, 10000});
  m.read("max_queued_lines", out.max_queued_lines, Range{1, 1024});
  m.read("max_lines_in_flight", out.max_lines_in_flight, Range{0, 1024});
  m.read("stream_lead_s", out.stream_lead_s, Range{0, 60});
  m.finish();
}

}  // namespace cdpr
