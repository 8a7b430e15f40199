#include "cdpr/sim/grbl_sim.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include <poll.h>
#include <unistd.h>

#include "cdpr/core/clock.hpp"
#include "cdpr/io/board_options.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/sim/pty.hpp"
#include "cdpr/sim/sim_options.hpp"

namespace cdpr::sim {

namespace {

constexpr std::size_t kLineMax = 80;  // grbl's LINE_BUFFER_SIZE

std::map<int, double> factory_settings(int axes, bool grblhal) {
  std::map<int, double> s{{0, 10},  {1, 25},  {2, 0},     {3, 0},  {4, 0},   {5, 0},   {6, 0},  {10, 1},
                          {11, 0.010}, {12, 0.002}, {13, 0}, {20, 0}, {21, 0}, {22, 0}, {23, 0}, {24, 25},
                          {25, 500}, {26, 250}, {27, 1}, {30, 1000}, {31, 0}, {32, 0}};
  for (int i = 0; i < axes; ++i) {
    s[100 + i] = 250;
    s[110 + i] = 500;
    s[120 + i] = 10;
    s[130 + i] = 200;
  }
  if (grblhal) s[376] = 1;  // grblHAL: axis A is rotary until $376=0
  return s;
}

bool integer_setting(int n) {
  return n < 100 && n != 11 && n != 12 && n != 24 && n != 25 && n != 26 && n != 27;
}

}  // namespace

GrblSimOptions grbl_sim_options(const SimBoardConfig& sim, const RobotModel* model, const BoardConfig* board) {
  GrblSimOptions o;
  o.classic = sim.classic;
  o.rx_buffer_bytes = sim.rx_buffer_bytes;
  o.planner_blocks = sim.planner_blocks;
  o.garbage_line_rate = sim.garbage_line_rate;
  if (sim.preload_settings && model && board) {
    for (int i = 0; i < kCables; ++i) {
      o.settings.emplace_back(100 + i, model->steps_per_mm(i));
      o.settings.emplace_back(110 + i, board->max_rate_mm_min[static_cast<std::size_t>(i)]);
      o.settings.emplace_back(120 + i, board->acceleration_mm_s2[static_cast<std::size_t>(i)]);
      o.settings.emplace_back(130 + i, model->robot().cable_max_mm - model->robot().cable_min_mm);
    }
    if (!sim.classic) o.settings.emplace_back(376, 0);
  }
  return o;
}

struct GrblSim::State {
  GrblSimOptions opt;
  Pty pty;
  std::string port_path;
  std::mutex mu;
  std::thread thread;
  std::atomic<bool> quit{false};
  std::mt19937_64 rng;

  // Board state.
  enum class Mode { idle, run, hold, jog, alarm } mode = Mode::idle;
  bool awaiting_reset = false;  // after a critical alarm grbl only listens for 0x18
  bool silent = false;
  bool unplugged = false;
  bool jog_cancel = false;
  bool absolute = true;
  double feed_mm_min = 0;
  int sticky_error = 0;
  std::map<int, double> settings;
  SimMotion motion{35};
  std::vector<char> rx;  // ring of unprocessed bytes
  std::size_t rx_head = 0, rx_count = 0;
  std::string current;   // line taken out of the RX buffer, waiting for the planner
  bool have_current = false;
  bool waiting_dwell = false;
  double dwell_until = -1;
  std::string out;
  std::uint64_t motion_lines = 0;
  std::uint64_t fail_nth = 0;
  int fail_code = 0;
  int report_count = 0;
  GrblSimStats stats;
  double last_step_s = 0;

  bool grblhal() const { return !opt.classic; }

  void apply_limits() {
    SimMotionLimits l;
    l.axes = opt.axes;
    for (int i = 0; i < opt.axes; ++i) {
      l.steps_per_mm[i] = settings[100 + i];
      l.max_rate_mm_s[i] = settings[110 + i] / 60.0;
      l.accel_mm_s2[i] = settings[120 + i];
    }
    l.junction_deviation_mm = settings[11];
    l.rotary_mask = 0;
    if (grblhal() && opt.axes >= 4) {
      // $376 bit 0 = axis A (the first axis after XYZ) is rotary: its travel is not in the feed length.
      const int mask = static_cast<int>(settings[376]);
      l.rotary_mask = static_cast<unsigned>(mask & ((1 << (opt.axes - 3)) - 1)) << 3;
    }
    motion.set_limits(l);
  }

  void send(const std::string& line) {
    if (unplugged) return;
    if (opt.garbage_line_rate > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < opt.garbage_line_rate) {
      // Line noise: a line of junk, and a few non-ASCII bytes inside the real line.
      static const char junk[] = "#%&*^@=\x01\x7f\xfe\xff";
      const int n = 1 + static_cast<int>(rng() % 12);
      for (int i = 0; i < n; ++i) out.push_back(junk[rng() % (sizeof junk - 1)]);
      out.push_back('\n');
      std::string noisy = line;
      noisy.insert(noisy.begin() + static_cast<long>(rng() % (noisy.size() + 1)), static_cast<char>(0x80 + rng() % 0x7f));
      out += noisy;
    } else {
      out += line;
    }
    out += "\r\n";
  }

  void ok() {
    ++stats.oks;
    if (drop_ok_nth != 0 && stats.oks == drop_ok_nth) return;  // injected: lost on the wire
    send("ok");
  }
  std::uint64_t drop_ok_nth = 0;
  void error(int code, bool gcode) {
    ++stats.errors;
    if (gcode && grblhal()) sticky_error = code;
    send("error:" + std::to_string(code));
  }

  void welcome() {
    send(opt.classic ? "Grbl 1.1h ['$' for help]" : "GrblHAL 1.1f ['$' or '$HELP' for help]");
    if (mode == Mode::alarm) send("[MSG:'$H'|'$X' to unlock]");
  }

  void status_report() {
    ++stats.status_reports;
    std::string s = "<";
    switch (mode) {
      case Mode::idle: s += "Idle"; break;
      case Mode::run: s += "Run"; break;
      case Mode::hold: s += motion.hold_complete() ? "Hold:0" : "Hold:1"; break;
      case Mode::jog: s += "Jog"; break;
      case Mode::alarm: s += "Alarm"; break;
    }
    const int mask = static_cast<int>(settings[10]);
    const SimAxes p = motion.position_mm();
    const bool mpos = (mask & 1) != 0;
    s += mpos ? "|MPos:" : "|WPos:";
    char buf[64];
    for (int i = 0; i < opt.axes; ++i) {
      std::snprintf(buf, sizeof buf, "%s%.3f", i ? "," : "", p[i] - (mpos ? 0.0 : opt.work_offset_mm[i]));
      s += buf;
    }
    if (mask & 2) {
      s += "|Bf:" + std::to_string(motion.planner_free()) + "," + std::to_string(rx.size() - rx_count);
    }
    std::snprintf(buf, sizeof buf, "|FS:%.0f,0", motion.speed_mm_s() * 60.0);
    s += buf;
    // Like grbl, the work offset comes only every few reports.
    if (!mpos && report_count++ % 10 == 0) {
      s += "|WCO:";
      for (int i = 0; i < opt.axes; ++i) {
        std::snprintf(buf, sizeof buf, "%s%.3f", i ? "," : "", opt.work_offset_mm[i]);
        s += buf;
      }
    }
    s += ">";
    send(s);
  }

  void reset() {
    ++stats.resets;
    const bool in_motion = motion.moving() && !motion.hold_complete();
    motion.flush();
    rx_head = rx_count = 0;
    have_current = false;
    waiting_dwell = false;
    sticky_error = 0;
    jog_cancel = false;
    motion.hold(false);
    absolute = true;
    feed_mm_min = 0;
    awaiting_reset = false;
    gc_pos = motion.position_mm();
    if (in_motion) {
      mode = Mode::alarm;
      send("ALARM:3");
    } else if (mode != Mode::alarm) {
      mode = Mode::idle;
    }
    welcome();
  }

  // Power lost and back: everything but the settings (EEPROM) is gone; the banner comes unasked.
  void power_up() {
    ++stats.resets;
    motion = SimMotion(static_cast<std::size_t>(opt.planner_blocks));
    apply_limits();
    rx_head = rx_count = 0;
    have_current = waiting_dwell = jog_cancel = false;
    sticky_error = 0;
    absolute = true;
    feed_mm_min = 0;
    gc_pos = motion.position_mm();
    awaiting_reset = false;
    mode = settings[22] != 0 ? Mode::alarm : Mode::idle;
    welcome();
  }

  // The stable name of the device (link_path) -> the current pty.
  Result<void> point_link() {
    if (opt.link_path.empty()) return {};
    ::unlink(opt.link_path.c_str());
    if (::symlink(port_path.c_str(), opt.link_path.c_str()) != 0) {
      return fail("sim board: symlink " + opt.link_path + ": " + std::strerror(errno));
    }
    return {};
  }

  void alarm(int code) {
    motion.flush();
    gc_pos = motion.position_mm();
    rx_head = rx_count = 0;
    have_current = false;
    waiting_dwell = false;
    mode = Mode::alarm;
    awaiting_reset = true;
    send("ALARM:" + std::to_string(code));
    send("[MSG:Reset to continue]");
  }

  void realtime_or_buffer(char c) {
    const auto u = static_cast<unsigned char>(c);
    if (c == 0x18) return reset();
    if (c == '?') return status_report();
    if (awaiting_reset) return;
    if (c == '!') {
      if (mode == Mode::run || mode == Mode::jog) {
        motion.hold(true);
        if (mode == Mode::jog) jog_cancel = true; else mode = Mode::hold;
      }
      return;
    }
    if (c == '~') {
      if (mode == Mode::hold) {
        motion.hold(false);
        mode = motion.idle() ? Mode::idle : Mode::run;
      }
      return;
    }
    if (u == 0x85) {
      if (mode == Mode::jog) {
        motion.hold(true);
        jog_cancel = true;
      }
      return;
    }
    if (u >= 0x80) return;  // other extended real-time commands: ignored
    if (rx_count == rx.size()) {
      ++stats.rx_overflow_bytes;  // a real board would lose this byte
      return;
    }
    rx[(rx_head + rx_count) % rx.size()] = c;
    ++rx_count;
    stats.peak_rx_used = std::max(stats.peak_rx_used, rx_count);
  }

  bool take_line() {
    for (std::size_t k = 0; k < rx_count; ++k) {
      const char c = rx[(rx_head + k) % rx.size()];
      if (c == '\n' || c == '\r') {
        current.clear();
        for (std::size_t j = 0; j < k; ++j) current.push_back(rx[(rx_head + j) % rx.size()]);
        rx_head = (rx_head + k + 1) % rx.size();
        rx_count -= k + 1;
        // "\r\n" from a host: the '\n' after a '\r' ends an empty line grbl would also answer.
        have_current = true;
        return true;
      }
    }
    return false;
  }

  // ---- line execution; returns false when the line must wait (planner full, dwell) ----
  bool execute(const std::string& raw) {
    std::string line;
    bool comment = false;
    for (char c : raw) {
      if (c == '(') comment = true;
      else if (c == ')') comment = false;
      else if (c == ';') break;
      else if (!comment && c != ' ' && c != '\t') line.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
    }
    if (raw.size() > kLineMax - 1) {
      error(11, false);
      return true;
    }
    if (line.empty()) {
      sticky_error = 0;
      ok();
      return true;
    }
    ++stats.lines_received;
    if (line[0] == '$') return system_command(line);
    if (mode == Mode::alarm) {
      error(9, true);
      return true;
    }
    if (sticky_error != 0) {
      error(sticky_error, true);
      return true;
    }
    return gcode(line, false);
  }

  bool system_command(const std::string& line) {
    sticky_error = 0;  // grblHAL: a '$' command clears the sticky error
    const bool busy = mode == Mode::run || mode == Mode::hold || mode == Mode::jog;
    if (line == "$") {
      send("[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]");
    } else if (line.rfind("$J=", 0) == 0) {
      if (mode != Mode::idle && mode != Mode::jog) {
        error(8, false);
        return true;
      }
      return gcode(line.substr(3), true);
    } else if (line == "$G") {
      send(std::string("[GC:G") + "1 G54 G17 G21 " + (absolute ? "G90" : "G91") + " G94 M5 M9 T0 F" +
           std::to_string(static_cast<int>(feed_mm_min)) + " S0]");
    } else if (line == "$$") {
      if (busy) {
        error(8, false);
        return true;
      }
      send_settings();
    } else if (line == "$X") {
      if (mode == Mode::alarm) {
        mode = Mode::idle;
        send("[MSG:Caution: Unlocked]");
      }
    } else if (busy) {
      error(8, false);
      return true;
    } else if (line == "$I") {
      send_build_info();
    } else if (line == "$H") {
      error(5, false);
      return true;
    } else if (line.size() > 1 && std::isdigit(static_cast<unsigned char>(line[1]))) {
      if (!write_setting(line)) return true;  // the error is sent
    } else {
      error(3, false);
      return true;
    }
    ok();
    return true;
  }

  /// `$$`: every setting, integers as integers.
  void send_settings() {
    char buf[64];
    for (const auto& [n, v] : settings) {
      if (integer_setting(n) || n == 376) {
        std::snprintf(buf, sizeof buf, "$%d=%d", n, static_cast<int>(v));
      } else {
        std::snprintf(buf, sizeof buf, "$%d=%.3f", n, v);
      }
      send(buf);
    }
  }

  /// `$I`: version and build options (planner blocks, RX buffer size, axes) as each firmware says them.
  void send_build_info() {
    if (opt.classic) {
      send("[VER:1.1h.20190830:]");
      send("[OPT:V," + std::to_string(motion.planner_free() + (motion.idle() ? 0 : 0)) + "," +
           std::to_string(rx.size() + 1) + "]");
    } else {
      send("[VER:1.1f.20231210:]");
      send("[OPT:VNMSL," + std::to_string(opt.planner_blocks) + "," + std::to_string(rx.size() + 1) + "," +
           std::to_string(opt.axes) + ",0]");
      send(std::string("[AXS:") + std::to_string(opt.axes) + ":" + std::string(kGrblAxisLetters.substr(0, static_cast<std::size_t>(opt.axes))) + "]");
      send("[FIRMWARE:grblHAL]");
    }
  }

  /// `$N=value`; false after sending the error of a malformed, unknown or out-of-range one.
  bool write_setting(const std::string& line) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      error(3, false);
      return false;
    }
    char* end = nullptr;
    const long n = std::strtol(line.c_str() + 1, &end, 10);
    const std::string vs = line.substr(eq + 1);
    char* vend = nullptr;
    const double v = std::strtod(vs.c_str(), &vend);
    if (end != line.c_str() + eq || vs.empty() || *vend != '\0' || !std::isfinite(v)) {
      error(2, false);
      return false;
    }
    if (settings.find(static_cast<int>(n)) == settings.end()) {
      error(3, false);
      return false;
    }
    if (v < 0) {
      error(4, false);
      return false;
    }
    if (n >= 100 && n < 140 && v <= 0 && n < 130) {
      error(4, false);
      return false;
    }
    settings[static_cast<int>(n)] = v;
    apply_limits();
    return true;
  }

  /// The words of one G-code line: G and M codes in order, every other letter once.
  struct GcodeWords {
    std::map<char, double> words;
    std::vector<int> gs;  ///< G codes times 10 (G1 = 10, G90.1 = 901)
    std::vector<int> ms;
  };
  /// The modal state a line asks for.
  struct GcodeModes {
    bool dwell = false;
    bool motion_g1 = true;
    bool rapid = false;
    bool abs_mode = true;
  };

  bool gcode(const std::string& line, bool jog) {
    GcodeWords w;
    if (!parse_words(line, w)) return true;  // the error is sent
    GcodeModes m;
    m.abs_mode = absolute;
    if (!parse_modes(w, m)) return true;
    bool has_axis = false;
    for (int i = 0; i < opt.axes; ++i) has_axis = has_axis || w.words.count(kGrblAxisLetters[static_cast<std::size_t>(i)]);
    if (m.dwell) return gcode_dwell(w.words);
    if (!w.ms.empty() && !has_axis) {
      if (!motion.idle()) return false;  // M2/M30 synchronise too
      ok();
      return true;
    }
    return gcode_motion(w.words, m, has_axis, jog);
  }

  /// Splits a line into words; false after sending the error of a malformed one.
  bool parse_words(const std::string& line, GcodeWords& w) {
    for (std::size_t i = 0; i < line.size();) {
      const char letter = line[i];
      if (letter < 'A' || letter > 'Z') {
        error(1, true);
        return false;
      }
      std::size_t j = i + 1;
      while (j < line.size() && (std::isdigit(static_cast<unsigned char>(line[j])) || line[j] == '.' || line[j] == '-' || line[j] == '+')) ++j;
      const std::string num = line.substr(i + 1, j - i - 1);
      char* end = nullptr;
      const double v = std::strtod(num.c_str(), &end);
      if (num.empty() || *end != '\0' || !std::isfinite(v)) {
        error(2, true);
        return false;
      }
      if (letter == 'G') {
        w.gs.push_back(static_cast<int>(std::lround(v * 10)));
      } else if (letter == 'M') {
        w.ms.push_back(static_cast<int>(v));
      } else {
        const int axis = grbl_axis_index(letter);
        const bool axis_ok = axis >= 0 && axis < opt.axes;
        if (!axis_ok && letter != 'F' && letter != 'P' && letter != 'N' && letter != 'S' && letter != 'T') {
          error(20, true);
          return false;
        }
        if (w.words.count(letter)) {
          error(25, true);
          return false;
        }
        w.words[letter] = v;
      }
      i = j;
    }
    return true;
  }

  /// The G and M codes of a line; false after sending the error of an unsupported one.
  bool parse_modes(const GcodeWords& w, GcodeModes& m) {
    for (int g : w.gs) {
      switch (g) {
        case 0: m.rapid = true; m.motion_g1 = false; break;
        case 10: m.rapid = false; m.motion_g1 = true; break;
        case 40: m.dwell = true; break;
        case 900: m.abs_mode = true; break;
        case 910: m.abs_mode = false; break;
        case 170: case 210: case 940: case 540: break;
        case 530: break;
        default: error(20, true); return false;
      }
    }
    for (int code : w.ms) {
      if (code != 2 && code != 30 && code != 5 && code != 3 && code != 9) {
        error(20, true);
        return false;
      }
    }
    return true;
  }

  /// G4: waits for the planner to empty, then dwells. False while the line must wait.
  bool gcode_dwell(std::map<char, double>& words) {
    if (!words.count('P')) {
      error(2, true);
      return true;
    }
    if (words['P'] < 0) {
      error(4, true);
      return true;
    }
    if (!motion.idle() || motion.moving()) return false;
    if (dwell_until < 0) dwell_until = monotonic_now_s() + words['P'];
    if (monotonic_now_s() < dwell_until) return false;
    dwell_until = -1;
    ok();
    return true;
  }

  /// A motion (or feed-only) line; false while it must wait for room in the planner.
  bool gcode_motion(std::map<char, double>& words, const GcodeModes& m, bool has_axis, bool jog) {
    if (jog && (!words.count('F') || words['F'] <= 0)) {
      error(22, false);
      return true;
    }
    if (!jog) {
      absolute = m.abs_mode;
      if (words.count('F')) {
        if (words['F'] <= 0) {
          error(4, true);
          return true;
        }
        feed_mm_min = words['F'];
      }
    }
    if (!has_axis) {
      ok();
      return true;
    }
    if (!jog && !m.rapid && m.motion_g1 && feed_mm_min <= 0) {
      error(22, true);
      return true;
    }
    if (motion.planner_full()) return false;  // the line waits, as grbl's does
    if (!jog) {
      ++motion_lines;
      if (fail_nth != 0 && motion_lines == fail_nth) {
        error(fail_code, true);
        return true;
      }
    }
    // grbl keeps the parser position unrounded; relative moves start from it.
    SimAxes target = gc_pos;
    const bool abs_target = jog ? m.abs_mode : absolute;
    for (int i = 0; i < opt.axes; ++i) {
      const char l = kGrblAxisLetters[static_cast<std::size_t>(i)];
      if (words.count(l)) target[i] = abs_target ? words[l] : target[i] + words[l];
    }
    const double f = jog ? words['F'] : (m.rapid ? 0.0 : feed_mm_min);
    motion.add_block(target, f);
    gc_pos = target;
    ++stats.blocks_planned;
    if (jog) {
      mode = Mode::jog;
    } else if (mode == Mode::idle) {
      mode = Mode::run;
    }
    ok();
    return true;
  }

  SimAxes gc_pos{};  // the G-code parser's position (targets before rounding to steps)

  void step_time() {
    const double t = monotonic_now_s();
    double dt = t - last_step_s;
    last_step_s = t;
    if (dt > 0.05) dt = 0.05;  // the thread was descheduled: do not jump
    if (silent || awaiting_reset) return;
    motion.step(dt);
    if (jog_cancel && motion.hold_complete()) {
      motion.flush();
      motion.hold(false);
      jog_cancel = false;
      rx_head = rx_count = 0;  // grbl discards the buffered jog lines too
      have_current = false;
      gc_pos = motion.position_mm();
      mode = Mode::idle;
    }
    if ((mode == Mode::run || mode == Mode::jog) && motion.idle()) mode = Mode::idle;
  }

  void process_lines() {
    if (silent || awaiting_reset) return;
    for (int guard = 0; guard < 64; ++guard) {
      if (!have_current && !take_line()) return;
      if (!execute(current)) return;  // waits for the planner
      have_current = false;
    }
  }

  // Booting: nothing is read, so whatever the host sends waits in the pty until the banner.
  void boot() {
    const double until = monotonic_now_s() + opt.boot_s;
    while (!quit.load() && monotonic_now_s() < until) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::lock_guard<std::mutex> lk(mu);
    welcome();
  }

  void loop() {
    if (opt.boot_s > 0) boot();
    last_step_s = monotonic_now_s();
    std::array<char, 512> buf;
    while (!quit.load()) {
      int fd = -1;
      {
        std::lock_guard<std::mutex> lk(mu);
        fd = unplugged ? -1 : pty.master_fd();
      }
      if (fd < 0) {
        // Unplugged: no I/O, but the board still executes what it had buffered.
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard<std::mutex> lk(mu);
        step_time();
        process_lines();  // replies are dropped by send() while unplugged
        continue;
      }
      pollfd p{fd, POLLIN, 0};
      ::poll(&p, 1, 1);
      std::lock_guard<std::mutex> lk(mu);
      if (unplugged) continue;
      if (p.revents & POLLIN) {
        const ssize_t n = ::read(fd, buf.data(), buf.size());
        if (n > 0 && !silent) {
          for (ssize_t i = 0; i < n; ++i) realtime_or_buffer(buf[static_cast<std::size_t>(i)]);
        }
      }
      step_time();
      process_lines();
      if (!out.empty() && !silent) {
        const ssize_t w = ::write(fd, out.data(), out.size());
        if (w > 0) out.erase(0, static_cast<std::size_t>(w));
        if (out.size() > (1u << 20)) out.clear();  // nobody is reading
      }
    }
  }
};

Result<std::unique_ptr<GrblSim>> GrblSim::start(const GrblSimOptions& options) {
  if (options.axes < 3 || options.axes > kSimMaxAxes) return fail("sim board: axes must be 3..6");
  auto pty = Pty::open();
  if (!pty) return std::unexpected(pty.error());
  std::unique_ptr<GrblSim> sim(new GrblSim());
  sim->s_ = std::make_unique<State>();
  State& s = *sim->s_;
  s.opt = options;
  if (s.opt.rx_buffer_bytes <= 0) s.opt.rx_buffer_bytes = options.classic ? 128 : 1024;
  if (s.opt.planner_blocks <= 0) s.opt.planner_blocks = options.classic ? 15 : 35;
  s.rx.assign(static_cast<std::size_t>(s.opt.rx_buffer_bytes - 1), '\0');
  s.stats.rx_usable = s.rx.size();
  s.motion = SimMotion(static_cast<std::size_t>(s.opt.planner_blocks));
  s.settings = factory_settings(s.opt.axes, !s.opt.classic);
  for (const auto& [n, v] : s.opt.settings) {
    if (s.settings.count(n)) s.settings[n] = v;
  }
  s.apply_limits();
  s.rng.seed(s.opt.seed);
  s.pty = std::move(*pty);
  s.port_path = s.pty.slave_path();
  if (auto l = s.point_link(); !l) return std::unexpected(l.error());
  // No welcome line now: like a USB board that printed it before the host opened the port.
  s.thread = std::thread([&s] { s.loop(); });
  return sim;
}

GrblSim::~GrblSim() {
  if (s_) {
    s_->quit = true;
    if (s_->thread.joinable()) s_->thread.join();
    if (!s_->opt.link_path.empty()) ::unlink(s_->opt.link_path.c_str());
  }
}

SimSteps GrblSim::position_steps() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  return s_->motion.position_steps();
}

SimAxes GrblSim::position_mm() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  return s_->motion.position_mm();
}

GrblSimStats GrblSim::stats() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  return s_->stats;
}

bool GrblSim::moving() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  return s_->motion.moving() && !s_->silent;
}

std::string GrblSim::state_name() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  switch (s_->mode) {
    case State::Mode::idle: return "Idle";
    case State::Mode::run: return "Run";
    case State::Mode::hold: return "Hold";
    case State::Mode::jog: return "Jog";
    case State::Mode::alarm: return "Alarm";
  }
  return "?";
}

double GrblSim::setting(int n) const {
  std::lock_guard<std::mutex> lk(s_->mu);
  auto it = s_->settings.find(n);
  return it == s_->settings.end() ? std::nan("") : it->second;
}

void GrblSim::trigger_alarm(int code) {
  std::lock_guard<std::mutex> lk(s_->mu);
  s_->alarm(code);
}

void GrblSim::set_silent(bool silent) {
  std::lock_guard<std::mutex> lk(s_->mu);
  s_->silent = silent;
  if (silent) s_->out.clear();
}

std::string GrblSim::port_path() const {
  std::lock_guard<std::mutex> lk(s_->mu);
  return s_->port_path;
}

void GrblSim::unplug() {
  std::lock_guard<std::mutex> lk(s_->mu);
  s_->unplugged = true;
  s_->pty.close();
  if (!s_->opt.link_path.empty()) ::unlink(s_->opt.link_path.c_str());
}

Result<void> GrblSim::replug(bool power_cycled) {
  auto pty = Pty::open();
  if (!pty) return std::unexpected(pty.error());
  std::lock_guard<std::mutex> lk(s_->mu);
  State& s = *s_;
  s.pty = std::move(*pty);
  s.port_path = s.pty.slave_path();
  s.unplugged = false;
  s.out.clear();
  if (power_cycled) s.power_up();
  return s.point_link();
}

void GrblSim::drop_ok(std::uint64_t nth) {
  std::lock_guard<std::mutex> lk(s_->mu);
  s_->drop_ok_nth = s_->stats.oks + nth;
}

void GrblSim::fail_gcode_line(std::uint64_t nth, int code) {
  std::lock_guard<std::mutex> lk(s_->mu);
  s_->fail_nth = s_->motion_lines + nth;
  s_->fail_code = code;
}

}  // namespace cdpr::sim
