// The `control:` config section: the fixed-rate control loop that feeds the board
// (control/motion_loop.hpp). Units in names; read at start-up only.
#pragma once

namespace cdpr {

class YamlMap;

struct ControlConfig {
  double loop_rate_hz = 500.0;  ///< control loop rate (absolute clock_nanosleep)
  /// Lines the loop keeps queued on the host side ahead of what the board's RX buffer holds.
  int max_queued_lines = 16;
  /// Cap on lines in the board (sent, not yet acknowledged); 0 = as many as the RX buffer holds.
  /// A small cap keeps the latency between a command and the motion short.
  int max_lines_in_flight = 0;
  /// Paced streaming: a G1 line is sent at most this long before its planned start, s; 0 = as
  /// fast as the board takes them. Bounds how far the board runs behind the plan (the delay of a
  /// visual correction).
  double stream_lead_s = 0.25;
};

void parse_control_section(YamlMap& m, ControlConfig& out);

}  // namespace cdpr
