#include <cmath>
#include <cstdio>
#include <string>

#include "cdpr/control/controller.hpp"
#include "cdpr/control/path.hpp"

namespace cdpr::control {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::idle: return "idle";
    case Mode::calibrating: return "calibrating";
    case Mode::homing: return "homing";
    case Mode::moving: return "moving";
    case Mode::verifying: return "verifying";
    case Mode::holding: return "holding";
    case Mode::fault: return "fault";
  }
  return "?";
}

std::string describe(const CalibrationTiming& t) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%.1f s: travel %.1f s (%d moves), cable moves %.1f s (%d), at rest %.1f s (%d measurements, %d frames), "
                "solve %.1f s, other %.1f s",
                t.total_s(), t.travel_s, t.moves, t.cable_s, t.cable_moves, t.rest_s, t.measurements, t.frames, t.solve_s,
                t.other_s);
  return buf;
}

namespace {
struct CommandSpec {
  const char* name;
  CommandKind kind;
  int min_args;
  int max_args;
  bool needs_text;
  const char* usage;
};
constexpr CommandSpec kCommands[] = {
    {"home", CommandKind::home, 0, 0, false, "home"},
    {"goto", CommandKind::go_to, 2, 3, false, "goto X Y [SPEED]"},
    {"line", CommandKind::line, 4, 5, false, "line X1 Y1 X2 Y2 [SPEED]"},
    {"circle", CommandKind::circle, 3, 4, false, "circle CX CY RADIUS [SPEED]"},
    {"square", CommandKind::square, 3, 4, false, "square CX CY SIDE [SPEED]"},
    {"path", CommandKind::path, 0, 1, true, "path FILE.csv [SPEED]"},
    {"stop", CommandKind::stop, 0, 0, false, "stop"},
    {"estop", CommandKind::estop, 0, 0, false, "estop"},
    {"clear", CommandKind::clear, 0, 0, false, "clear"},
    {"calibrate", CommandKind::calibrate, 0, 1, false, "calibrate [POSES]"},
    {"verify", CommandKind::verify, 0, 2, false, "verify [POSES [SEED]]"},
    {"scan", CommandKind::scan, 0, 1, true, "scan PLAN.csv --out DIR [SPEED]"},
};

// An unknown name as the refusal shows it: untrusted input of any size and any bytes, so at most
// 64 of them, and every byte that is not printable ASCII as \xNN (a newline or NUL in it must
// not break the one-line reason, the daemon's log line or the client's terminal).
std::string echoed_name(std::string_view name) {
  constexpr std::size_t kEchoMax = 64;
  std::string shown;
  for (const char c : name.substr(0, kEchoMax)) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7f) {
      shown += c;
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", b);
      shown += hex;
    }
  }
  if (name.size() > kEchoMax) shown += "... (" + std::to_string(name.size()) + " bytes)";
  return shown;
}

// calibrate and verify take counts, not a SPEED: they move at the configured speeds.
bool takes_speed(CommandKind k) { return k != CommandKind::calibrate && k != CommandKind::verify; }
}  // namespace

std::optional<double> command_speed_mm_s(const ControllerCommand& cmd) {
  for (const auto& spec : kCommands) {
    if (spec.kind != cmd.kind || !takes_speed(spec.kind)) continue;
    if (static_cast<int>(cmd.args.size()) == spec.max_args && spec.max_args > spec.min_args) return cmd.args.back();
  }
  return std::nullopt;
}

const char* to_string(CommandKind k) {
  for (const auto& c : kCommands) {
    if (c.kind == k) return c.name;
  }
  return "?";
}

Result<ControllerCommand> parse_command(std::int64_t id, std::string_view name, std::span<const double> args,
                                        std::string_view text) {
  for (const auto& spec : kCommands) {
    if (name != spec.name) continue;
    const int n = static_cast<int>(args.size());
    if (n < spec.min_args || n > spec.max_args) {
      return fail("malformed command: " + std::string(name) + " takes " +
                  (spec.min_args == spec.max_args ? std::to_string(spec.min_args)
                                                  : std::to_string(spec.min_args) + " to " + std::to_string(spec.max_args)) +
                  " numbers, got " + std::to_string(n) + " (usage: " + spec.usage + ")");
    }
    for (double a : args) {
      if (!std::isfinite(a)) return fail("malformed command: " + std::string(name) + ": arguments must be finite numbers");
    }
    if (spec.needs_text && text.empty()) {
      return fail("malformed command: " + std::string(name) + " needs a file (usage: " + spec.usage + ")");
    }
    if (spec.kind == CommandKind::scan) {
      if (auto parts = split_scan_command_text(text); !parts) return fail("malformed command: " + parts.error().message);
    }
    if (spec.kind == CommandKind::calibrate && n == 1 && (args[0] < 4 || args[0] != std::floor(args[0]))) {
      return fail("malformed command: calibrate POSES must be a whole number of at least 4");
    }
    if (spec.kind == CommandKind::verify && n >= 1 && (args[0] < 1 || args[0] > kMaxVerifyPoses || args[0] != std::floor(args[0]))) {
      return fail("malformed command: verify POSES must be a whole number from 1 to " + std::to_string(kMaxVerifyPoses));
    }
    if (spec.kind == CommandKind::verify && n == 2 && (args[1] < 0 || args[1] > 4294967295.0 || args[1] != std::floor(args[1]))) {
      return fail("malformed command: verify SEED must be a whole number from 0 to 4294967295");
    }
    if (takes_speed(spec.kind) && n == spec.max_args && n > spec.min_args && !(args[n - 1] > 0)) {
      return fail("malformed command: " + std::string(name) + " SPEED must be greater than 0 mm/s");
    }
    ControllerCommand c;
    c.id = id;
    c.kind = spec.kind;
    c.args.assign(args.begin(), args.end());
    c.text = std::string(text);
    return c;
  }
  const std::string shown = echoed_name(name);
  return fail("malformed command: unknown command '" + shown +
              "' (home, goto, line, circle, square, path, stop, estop, clear, calibrate, verify, scan)");
}

std::string scan_command_text(std::string_view plan_path, std::string_view out_dir) {
  return std::string(plan_path) + "\n" + std::string(out_dir);
}

Result<std::pair<std::string, std::string>> split_scan_command_text(std::string_view text) {
  const auto nl = text.find('\n');
  if (nl == std::string_view::npos || nl == 0 || nl + 1 >= text.size() || text.find('\n', nl + 1) != std::string_view::npos) {
    return fail("scan needs a plan file and an output folder (usage: scan PLAN.csv --out DIR [SPEED])");
  }
  return std::pair<std::string, std::string>(std::string(text.substr(0, nl)), std::string(text.substr(nl + 1)));
}

void load_path_points(ControllerCommand& cmd) {
  if (cmd.kind != CommandKind::path) return;
  auto points = read_polyline_csv(cmd.text);
  if (points) {
    cmd.points = std::move(*points);
    cmd.points_error.clear();
  } else {
    cmd.points.clear();
    cmd.points_error = points.error().message;
  }
}

}  // namespace cdpr::control
