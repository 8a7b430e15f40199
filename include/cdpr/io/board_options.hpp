// The `board:` config section: the grbl motion board on a serial port (io/grbl_link.hpp).
// Units in names; read at start-up only.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "cdpr/robot/cable_count.hpp"

namespace cdpr {

class YamlMap;

/// grbl's axis letters in the order of a status report's coordinates and of the settings
/// ($100 is X's steps/mm, $101 Y's, ...): a board axis index is a position in this string.
inline constexpr std::string_view kGrblAxisLetters = "XYZABCUVW";

/// The board axis index (0 = X) of `letter`, or -1 when grbl has no such axis.
constexpr int grbl_axis_index(char letter) {
  const auto i = kGrblAxisLetters.find(letter);
  return i == std::string_view::npos ? -1 : static_cast<int>(i);
}

struct BoardConfig {
  std::string port = "sim";  ///< serial device (a pty path works too); "sim" = the daemon's simulated board
  int baud = 115200;
  double status_poll_rate_hz = 10.0;  ///< how often `?` is sent
  /// A board that sends nothing for this long although it was asked (`?` is always pending)
  /// is a fault; also the limit for start-up replies.
  double response_timeout_s = 2.0;
  /// Usable RX buffer bytes for character counting; 0 = from `$I` [OPT:...] (size - 1), 127 if absent.
  int rx_buffer_bytes = 0;
  bool unlock_on_startup = false;  ///< send `$X` when the board starts in alarm
  std::string axis_letters = "XYZA";  ///< the board axis of each cable, in cable order
  /// Expected $110-$113 (max rate, mm/min) and $120-$123 (acceleration, mm/s^2) per axis.
  std::array<double, kCables> max_rate_mm_min{9000, 9000, 9000, 9000};
  std::array<double, kCables> acceleration_mm_s2{500, 500, 500, 500};
  /// The daemon reopening a port that vanished: first delay, growth factor per failed attempt,
  /// largest delay (like capture.reopen).
  double reopen_initial_s = 0.5;
  double reopen_factor = 2.0;
  double reopen_max_s = 10.0;
};


void parse_board_section(YamlMap& m, BoardConfig& out);

}  // namespace cdpr
