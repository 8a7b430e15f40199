#include "cdpr/io/grbl_protocol.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace cdpr::io {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_int(std::string_view s, int& out) {
  if (s.empty()) return false;
  int v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  out = v;  // only a complete number is stored
  return true;
}

// "a,b,c" into up to kGrblMaxAxes doubles; returns the count, -1 on a malformed list.
int parse_list(std::string_view s, std::array<double, kGrblMaxAxes>& out) {
  int n = 0;
  while (true) {
    const auto comma = s.find(',');
    const std::string_view item = s.substr(0, comma);
    if (n >= kGrblMaxAxes || !parse_double(item, out[n])) return -1;
    ++n;
    if (comma == std::string_view::npos) return n;
    s.remove_prefix(comma + 1);
  }
}

struct StateName {
  const char* name;
  GrblState state;
};
constexpr StateName kStates[] = {{"Idle", GrblState::idle},   {"Run", GrblState::run},
                                 {"Hold", GrblState::hold},   {"Jog", GrblState::jog},
                                 {"Alarm", GrblState::alarm}, {"Door", GrblState::door},
                                 {"Check", GrblState::check}, {"Home", GrblState::home},
                                 {"Sleep", GrblState::sleep}, {"Tool", GrblState::tool}};

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

/// An MPos, WPos or WCO field; `pos_axes` is set by a position (not by a WCO alone).
Result<void> parse_position(std::string_view key, std::string_view val, GrblStatus& st, int& pos_axes) {
  auto& dst = key == "MPos" ? st.mpos_mm : key == "WPos" ? st.wpos_mm : st.wco_mm;
  const int n = parse_list(val, dst);
  if (n < 1) return fail("bad " + std::string(key) + " '" + std::string(val) + "'");
  if (key == "WCO") {
    st.has_wco = true;
  } else {
    if (st.has_mpos || st.has_wpos) return fail("both MPos and WPos in status report");
    (key == "MPos" ? st.has_mpos : st.has_wpos) = true;
    pos_axes = n;
  }
  if (st.axes != 0 && st.axes != n) return fail("axis counts of MPos/WPos and WCO differ");
  st.axes = n;
  return {};
}

}  // namespace

const char* to_string(GrblState s) {
  for (const auto& n : kStates) {
    if (n.state == s) return n.name;
  }
  return "Unknown";
}

Result<GrblStatus> parse_status(std::string_view line) {
  line = trim(line);
  if (line.size() < 2 || line.front() != '<' || line.back() != '>') {
    return fail("status report must be enclosed in '<' and '>'");
  }
  std::string_view body = line.substr(1, line.size() - 2);
  if (body.find_first_of("<>") != std::string_view::npos) return fail("nested '<' or '>' in status report");
  GrblStatus st;
  bool have_state = false;
  int pos_axes = -1;
  std::size_t start = 0;
  while (true) {
    const auto bar = body.find('|', start);
    const std::string_view field = body.substr(start, bar == std::string_view::npos ? bar : bar - start);
    if (field.empty()) return fail("empty field in status report");
    const auto colon = field.find(':');
    const std::string_view key = field.substr(0, colon);
    const std::string_view val = colon == std::string_view::npos ? std::string_view() : field.substr(colon + 1);
    bool is_state = false;
    for (const auto& n : kStates) {
      if (key == n.name) {
        if (have_state) return fail("two states in status report");
        st.state = n.state;
        have_state = true;
        is_state = true;
        if (colon != std::string_view::npos && !parse_int(val, st.substate)) {
          return fail("bad substate '" + std::string(val) + "'");
        }
      }
    }
    if (is_state) {
    } else if (colon == std::string_view::npos) {
      return fail("unknown state '" + std::string(field) + "'");
    } else if (key == "MPos" || key == "WPos" || key == "WCO") {
      if (auto r = parse_position(key, val, st, pos_axes); !r) return std::unexpected(r.error());
    } else if (key == "Bf") {
      const auto comma = val.find(',');
      if (comma == std::string_view::npos || !parse_int(val.substr(0, comma), st.planner_blocks_free) ||
          !parse_int(val.substr(comma + 1), st.rx_bytes_free) || st.planner_blocks_free < 0 || st.rx_bytes_free < 0) {
        return fail("bad Bf '" + std::string(val) + "'");
      }
      st.has_buffer = true;
    } else if (key == "FS" || key == "F") {
      std::array<double, kGrblMaxAxes> v{};
      const int n = parse_list(val, v);
      if (n < 1 || n > 2 || (key == "F" && n != 1)) return fail("bad " + std::string(key) + " '" + std::string(val) + "'");
      st.has_feed = true;
      st.feed_mm_min = v[0];
      st.spindle_rpm = n == 2 ? v[1] : 0.0;
    } else if (key == "Ln") {
      int ln = 0;
      if (!parse_int(val, ln)) return fail("bad Ln '" + std::string(val) + "'");
      st.line_number = ln;
    } else if (key == "Pn") {
      st.pins = std::string(val);
    } else {
      // Ov:, A:, SD:, and fields of newer firmware: ignored, but their characters must be sane.
      for (char c : field) {
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) {
          return fail("garbage in status report");
        }
      }
    }
    if (bar == std::string_view::npos) break;
    start = bar + 1;
  }
  if (!have_state) return fail("status report without a state");
  if (pos_axes < 0) st.axes = 0;  // a WCO alone says nothing about the position
  return st;
}

std::size_t clean_line(char* data, std::size_t size) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const auto c = static_cast<unsigned char>(data[i]);
    if (c >= 0x20 && c <= 0x7e) data[out++] = static_cast<char>(c);
  }
  return out;
}

GrblLine classify_line(std::string_view line) {
  line = trim(line);
  GrblLine g;
  g.text = line;
  if (line.empty()) return g;
  if (line == "ok") {
    g.kind = GrblLineKind::ok;
  } else if (starts_with(line, "error:") && parse_int(line.substr(6), g.code)) {
    g.kind = GrblLineKind::error;
  } else if (starts_with(line, "ALARM:") && parse_int(line.substr(6), g.code)) {
    g.kind = GrblLineKind::alarm;
  } else if (line.front() == '<' && line.back() == '>') {
    g.kind = GrblLineKind::status;
  } else if (line.front() == '[' && line.back() == ']') {
    g.text = line.substr(1, line.size() - 2);
    if (starts_with(g.text, "MSG:")) {
      g.kind = GrblLineKind::message;
      g.text = g.text.substr(4);
    } else {
      g.kind = GrblLineKind::feedback;
    }
  } else if (parse_welcome(line)) {
    g.kind = GrblLineKind::welcome;
  } else if (line.front() == '$') {
    const auto eq = line.find('=');
    if (eq != std::string_view::npos && parse_int(line.substr(1, eq - 1), g.code) &&
        parse_double(trim(line.substr(eq + 1)), g.value)) {
      g.kind = GrblLineKind::setting;
    } else {
      g.kind = GrblLineKind::other;
    }
  } else {
    g.kind = GrblLineKind::other;
  }
  return g;
}

std::optional<GrblWelcome> parse_welcome(std::string_view line) {
  line = trim(line);
  GrblWelcome w;
  std::string_view rest;
  if (starts_with(line, "GrblHAL ")) {
    w.firmware = "GrblHAL";
    w.grblhal = true;
    rest = line.substr(8);
  } else if (starts_with(line, "Grbl ")) {
    w.firmware = "Grbl";
    rest = line.substr(5);
  } else {
    return std::nullopt;
  }
  const auto sp = rest.find(' ');
  w.version = std::string(rest.substr(0, sp));
  // The version starts with a digit ("1.1h", "3.4"); anything else is not a welcome line.
  if (w.version.empty() || w.version.front() < '0' || w.version.front() > '9') return std::nullopt;
  return w;
}

std::optional<GrblOptions> parse_opt(std::string_view s) {
  if (!starts_with(s, "OPT:")) return std::nullopt;
  s.remove_prefix(4);
  GrblOptions o;
  const auto c1 = s.find(',');
  o.codes = std::string(s.substr(0, c1));
  if (c1 == std::string_view::npos) return o;
  s.remove_prefix(c1 + 1);
  const auto c2 = s.find(',');
  int v = 0;
  if (parse_int(s.substr(0, c2), v) && v > 0) o.planner_blocks = v;
  if (c2 == std::string_view::npos) return o;
  s.remove_prefix(c2 + 1);
  const auto c3 = s.find(',');
  if (parse_int(s.substr(0, c3), v) && v > 0) o.rx_buffer_bytes = v;
  return o;
}

std::string grbl_error_text(int code) {
  switch (code) {
    case 1: return "G-code words consist of a letter and a value; letter was not found";
    case 2: return "missing the expected G-code word value or numeric value format is not valid";
    case 3: return "grbl '$' system command was not recognized or supported";
    case 4: return "negative value received for an expected positive value";
    case 5: return "homing cycle failure; homing is not enabled via settings";
    case 8: return "grbl '$' command cannot be used unless grbl is idle";
    case 9: return "G-code commands are locked out during alarm or jog state";
    case 11: return "max characters per line exceeded; line was not processed";
    case 15: return "jog target exceeds machine travel";
    case 20: return "unsupported or invalid G-code command found in block";
    case 22: return "feed rate has not yet been set or is undefined";
    case 24: return "two G-code commands that both require axis words in the block";
    case 25: return "a G-code word was repeated in the block";
    case 26: return "no axis words found in a block that needs them";
    case 33: return "the motion command has an invalid target";
    default: return "grbl error " + std::to_string(code);
  }
}

std::string grbl_alarm_text(int code) {
  switch (code) {
    case 1: return "hard limit triggered; position lost, re-homing recommended";
    case 2: return "soft limit: motion target exceeds machine travel";
    case 3: return "reset while in motion; position may be lost";
    case 4: return "probe fail: probe not in the expected initial state";
    case 5: return "probe fail: probe did not contact the workpiece";
    case 6: return "homing fail: reset during active homing cycle";
    case 7: return "homing fail: door opened during homing";
    case 8: return "homing fail: pull off failed to clear the limit switch";
    case 9: return "homing fail: could not find the limit switch";
    case 10: return "e-stop asserted";
    default: return "grbl alarm " + std::to_string(code);
  }
}

namespace {
// Appends v with up to `decimals` decimals, trailing zeros removed (short lines matter with a
// 127-byte RX buffer).
bool append_number(char*& p, char* end, double v, int decimals) {
  char tmp[48];
  const int n = std::snprintf(tmp, sizeof tmp, "%.*f", decimals, v);
  if (n <= 0 || n >= static_cast<int>(sizeof tmp)) return false;
  int len = n;
  if (std::memchr(tmp, '.', static_cast<std::size_t>(len)) != nullptr) {
    while (len > 0 && tmp[len - 1] == '0') --len;
    if (len > 0 && tmp[len - 1] == '.') --len;
  }
  if (len == 2 && tmp[0] == '-' && tmp[1] == '0') len = 1, tmp[0] = '0';
  if (end - p < len) return false;
  std::memcpy(p, tmp, static_cast<std::size_t>(len));
  p += len;
  return true;
}
}  // namespace

std::size_t format_g1(char* out, std::size_t cap, std::string_view letters, const std::array<double, kCables>& axis_mm,
                      double feed_mm_min) {
  if (letters.size() != 4 || cap < 4) return 0;
  char* p = out;
  char* end = out + cap - 1;  // room for '\n'
  *p++ = 'G';
  *p++ = '1';
  for (int i = 0; i < kCables; ++i) {
    if (!std::isfinite(axis_mm[i]) || p >= end) return 0;
    *p++ = letters[static_cast<std::size_t>(i)];
    if (!append_number(p, end, axis_mm[i], 4)) return 0;
  }
  if (!std::isfinite(feed_mm_min) || feed_mm_min <= 0 || p >= end) return 0;
  *p++ = 'F';
  if (!append_number(p, end, feed_mm_min, 3)) return 0;
  *p++ = '\n';
  return static_cast<std::size_t>(p - out);
}

}  // namespace cdpr::io
