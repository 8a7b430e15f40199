// The grbl 1.1 serial protocol, host side, as pure functions: classifying the board's lines,
// parsing status reports, settings and [OPT:] lines, formatting G1 lines, and the meaning of
// error and alarm codes. No I/O, no allocation except where a std::string is returned;
// any thread.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/cable_count.hpp"

namespace cdpr::io {

inline constexpr int kGrblMaxAxes = 6;

enum class GrblState { unknown, idle, run, hold, jog, alarm, door, check, home, sleep, tool };
const char* to_string(GrblState s);

/// A status report `<Idle|MPos:...|Bf:15,128|FS:0,0>`. Fields after '<' may come in any order and
/// any subset except that the state is required; the host keeps the last WCO (grbl sends it only
/// now and then) to turn WPos into MPos.
struct GrblStatus {
  GrblState state = GrblState::unknown;
  int substate = -1;  ///< Hold:0 (hold complete) / Hold:1 (decelerating), Door:n; -1 if none
  int axes = 0;       ///< number of coordinates in MPos/WPos
  bool has_mpos = false, has_wpos = false, has_wco = false;
  std::array<double, kGrblMaxAxes> mpos_mm{}, wpos_mm{}, wco_mm{};
  bool has_buffer = false;
  int planner_blocks_free = 0;
  int rx_bytes_free = 0;
  bool has_feed = false;
  double feed_mm_min = 0;
  double spindle_rpm = 0;
  std::optional<long> line_number;
  std::string pins;  ///< Pn: limit/probe/door pins, e.g. "XZ"
};

/// Parses a status report. Rejects (with a reason) anything that is not one well-formed report:
/// missing '<' / '>', no state, an unknown state, a malformed number or an axis count mismatch.
/// Unknown field names are accepted and ignored (newer firmware adds fields).
Result<GrblStatus> parse_status(std::string_view line);

enum class GrblLineKind {
  empty,     ///< nothing left after removing garbage bytes
  ok,        ///< `ok`
  error,     ///< `error:N` (code)
  alarm,     ///< `ALARM:N` (code)
  status,    ///< `<...>`
  message,   ///< `[MSG:...]` (text = what is inside)
  feedback,  ///< any other `[...]`, e.g. [VER:], [OPT:], [GC:], [echo:] (text = inside)
  welcome,   ///< `Grbl 1.1h ['$' for help]`, `GrblHAL 1.1f ...`
  setting,   ///< `$100=160.000` (code = number, value)
  other      ///< anything else: reported as garbled, never fatal
};

struct GrblLine {
  GrblLineKind kind = GrblLineKind::empty;
  int code = 0;
  double value = 0;
  std::string_view text;  ///< the cleaned line (or the bracket content); views the input
};

/// Classifies one received line (without its line end). Non-printable bytes must already have
/// been removed (see clean_line); leading/trailing spaces are ignored.
GrblLine classify_line(std::string_view line);

/// Removes bytes a grbl board never sends (control and non-ASCII bytes, e.g. line noise) in place;
/// returns the new length.
std::size_t clean_line(char* data, std::size_t size);

/// The welcome line's firmware: "Grbl" or "GrblHAL" (FluidNC says "Grbl" too), and the version.
struct GrblWelcome {
  std::string firmware;
  std::string version;
  bool grblhal = false;
};
std::optional<GrblWelcome> parse_welcome(std::string_view line);

/// `[OPT:VNMHL,35,1024]` (bracket content "OPT:VNMHL,35,1024"): planner blocks and RX buffer size
/// when the firmware reports them.
struct GrblOptions {
  std::string codes;
  std::optional<int> planner_blocks;
  std::optional<int> rx_buffer_bytes;
};
std::optional<GrblOptions> parse_opt(std::string_view bracket_content);

/// One-line meanings of error and alarm codes (grbl 1.1 numbering).
std::string grbl_error_text(int code);
std::string grbl_alarm_text(int code);

/// Formats `G1X..Y..Z..A..F..` (4 decimals: the firmware rounds back to the same step) into
/// `out` with the trailing '\n'; returns the length, 0 if it does not fit.
std::size_t format_g1(char* out, std::size_t cap, std::string_view axis_letters,
                      const std::array<double, kCables>& axis_mm, double feed_mm_min);

}  // namespace cdpr::io
