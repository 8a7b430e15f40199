// `cdpr ctl [--config FILE] [--lcm-url URL] [--timeout-s S] [--wait] [--wait-timeout-s S]
//  [--record CSV] COMMAND ARGS...` and `cdpr ctl status`: command the cdpr-servo daemon over LCM
// (io/command_client.hpp does the protocol). The command is checked locally first (the
// daemon's own parse_command): a malformed one is exit 2 and nothing is sent. Prints one JSON
// line with the final acknowledgement; exit 0 accepted (with --wait: succeeded), 1 refused or
// failed, 3 no acknowledgement / completion within the timeout or the daemon lost, 2 bad
// arguments. Ctrl-C (or SIGTERM) while waiting sends `stop` for the command it started.
#include <atomic>
#include <charconv>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/io/command_client.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/runtime/scan_worker.hpp"

namespace cdpr::cli {

namespace {

struct CtlArgs {
  std::string config;
  std::string lcm_url;
  double timeout_s = 3.0;
  bool wait = false;
  double wait_timeout_s = 600.0;
  std::string record;
  std::string out;  ///< scan: the output folder
  std::vector<std::string> words;
};

// The URL rule of every program: --lcm-url, else LCM_DEFAULT_URL, else the config's lcm.url;
// the config is --config, else config/default.yaml when present, else the built-in defaults.
std::string lcm_url_of(const CtlArgs& a) {
  std::string config_url = LcmConfig{}.url;
  if (!a.config.empty()) {
    config_url = load_config(a.config).lcm.url;
  } else if (a.lcm_url.empty() && std::filesystem::exists("config/default.yaml")) {
    config_url = load_config("config/default.yaml").lcm.url;
  }
  return io::select_lcm_url(a.lcm_url, config_url);
}

double number(const std::string& name, const std::string& w) {
  double v = 0;
  const char* b = w.data();
  const char* e = b + w.size();
  if (b != e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (w.empty() || ec != std::errc() || p != e) throw UsageError("ctl " + name + ": '" + w + "' is not a number");
  return v;
}

std::unique_ptr<io::Bus> open_bus(const std::string& url) {
  auto bus = io::open_lcm_bus(url);
  if (!bus) throw UsageError(bus.error().message);
  return std::move(*bus);
}

std::unique_ptr<io::CommandClient> make_client(io::Bus& bus) {
  auto c = io::CommandClient::create(bus);
  if (!c) throw std::runtime_error(c.error().message);
  return std::move(*c);
}

nlohmann::json pose(const cdpr::pose2_t& p) { return nlohmann::json::array({p.x_mm, p.y_mm}); }

nlohmann::json state_json(const cdpr::state_t& s, double age_s) {
  return {{"age_s", age_s},
          {"utime", s.utime},
          {"sequence", s.sequence},
          {"mode", s.mode},
          {"fault", s.fault},
          {"active_command_id", s.active_command_id},
          {"homed", s.homed != 0},
          {"calibration_generation", s.calibration_generation},
          {"planned_mm", pose(s.planned)},
          {"commanded_mm", pose(s.commanded)},
          {"measured_mm", pose(s.measured)},
          {"measured_valid", s.measured_valid != 0},
          {"measured_sigma_mm", {s.measured_sigma_mm[0], s.measured_sigma_mm[1]}},
          {"measurement_age_s", s.measurement_age_s},
          {"correction_mm", pose(s.correction)},
          {"cable_length_mm", s.cable_length_mm},
          {"target_steps", s.target_steps},
          {"reported_steps", s.reported_steps},
          {"reported_valid", s.reported_valid != 0},
          {"board_mm", pose(s.board)},
          {"board_valid", s.board_valid != 0},
          {"loop_time_s", s.loop_time_s}};
}

// The latency breakdown: per stage from the capture time, the daemon's own part, the source's.
nlohmann::json latency_json(const cdpr::health_t& h) {
  static constexpr const char* kStages[5] = {"handed_over", "decoded", "detected", "control_tick", "state_published"};
  const auto figures = [](double p50, double p99, double max) {
    return nlohmann::json{{"p50_ms", p50}, {"p99_ms", p99}, {"max_ms", max}};
  };
  nlohmann::json from_capture = nlohmann::json::object();
  for (int i = 0; i < 5; ++i) from_capture[kStages[i]] = figures(h.latency_p50_ms[i], h.latency_p99_ms[i], h.latency_max_ms[i]);
  return {{"frames", h.latency_frames},
          {"from_capture", from_capture},
          {"daemon", figures(h.daemon_latency_p50_ms, h.daemon_latency_p99_ms, h.daemon_latency_max_ms)},
          {"source", figures(h.source_p50_ms, h.source_p99_ms, h.source_max_ms)}};
}

nlohmann::json health_json(const cdpr::health_t& h, double age_s) {
  nlohmann::json threads = nlohmann::json::array();
  for (const auto& t : h.threads) {
    threads.push_back({{"name", t.name}, {"loop_mean_s", t.loop_mean_s}, {"loop_max_s", t.loop_max_s},
                       {"period_s", t.period_s}, {"loops", t.loops}, {"overruns", t.overruns},
                       {"overruns_total", t.overruns_total}, {"loop_max_total_s", t.loop_max_total_s}});
  }
  return {{"age_s", age_s},
          {"utime", h.utime},
          {"frame_rate_hz", h.frame_rate_hz},
          {"processed_rate_hz", h.processed_rate_hz},
          {"frames_captured", h.frames_captured},
          {"frames_dropped", h.frames_dropped},
          {"frames_corrupt", h.frames_corrupt},
          {"latency_mean_s", h.latency_mean_s},
          {"latency_max_s", h.latency_max_s},
          {"threads", threads},
          {"camera_status", h.camera_status},
          {"link_status", h.link_status},
          {"drift_status", h.drift_status},
          {"camera_reopens", h.camera_reopens},
          {"link_reconnects", h.link_reconnects},
          {"frames_lost", h.frames_lost},
          {"frames_partial", h.frames_partial},
          {"latency", latency_json(h)}};
}

void run_status(const CtlArgs& a, Context& ctx) {
  if (a.words.size() > 1) throw UsageError("ctl status takes no arguments");
  const std::string url = lcm_url_of(a);
  auto bus = open_bus(url);
  auto client = make_client(*bus);
  auto t = client->listen(a.timeout_s);
  if (!t) throw std::runtime_error(t.error().message);
  if (!t->state && !t->health) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", a.timeout_s);
    std::string m = "cdpr: ctl status: nothing heard on ";
    m.append(url).append(" within ").append(buf).append(" s (is cdpr-servod running?)\n");
    std::cerr << m;
    ctx.exit_code = 3;
    return;
  }
  print_json({{"lcm_url", url},
              {"state", t->state ? state_json(*t->state, t->state_age_s) : nlohmann::json()},
              {"health", t->health ? health_json(*t->health, t->health_age_s) : nlohmann::json()}});
  ctx.exit_code = 0;
}

std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int) { g_interrupted.store(true, std::memory_order_relaxed); }

// While it lives, SIGINT and SIGTERM only set g_interrupted (the wait loop polls it every 0.1 s).
class InterruptGuard {
 public:
  InterruptGuard() {
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~InterruptGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

// The user interrupted a command the daemon accepted: stop the robot, say what happened.
std::string stop_after_interrupt(io::CommandClient& client, const io::CommandReply& r, double timeout_s) {
  if (!r.accepted || r.done) return "interrupted";
  io::CommandRequest stop;
  stop.name = "stop";
  io::CommandWaitOptions opt;
  opt.ack_timeout_s = timeout_s;
  auto s = client.send(stop, opt);
  const bool stopped = s && (s->outcome == io::CommandOutcome::accepted || s->outcome == io::CommandOutcome::succeeded);
  return stopped ? "interrupted: sent stop (accepted)" : "interrupted: sent stop, but the daemon did not acknowledge it";
}

// The command as it goes out, checked here with the daemon's own rules first (exit 2, nothing
// sent): its numbers, and the files a path or a scan names (the same host: ttl=0).
io::CommandRequest checked_request(const CtlArgs& a) {
  const std::string& name = a.words[0];
  io::CommandRequest req;
  req.name = name;
  std::size_t first_number = 1;
  const auto absolute = [](const std::string& p) { return std::filesystem::absolute(p).lexically_normal().string(); };
  if (name == "path" && a.words.size() > 1) {
    // The daemon has its own working directory: send an absolute path.
    req.text = absolute(a.words[1]);
    first_number = 2;
  }
  if (name == "scan") {
    if (a.words.size() < 2 || a.out.empty()) throw UsageError("ctl scan: usage: scan PLAN.csv --out DIR [SPEED]");
    req.text = control::scan_command_text(absolute(a.words[1]), absolute(a.out));
    first_number = 2;
  } else if (!a.out.empty()) {
    throw UsageError("ctl " + name + ": --out is for scan only");
  }
  for (std::size_t i = first_number; i < a.words.size(); ++i) req.args.push_back(number(name, a.words[i]));
  if (auto c = control::parse_command(1, req.name, req.args, req.text); !c) throw UsageError(c.error().message);
  if (name == "path") {
    // Same host (ttl=0): a file the daemon could not read is better reported here, before sending.
    if (auto pts = control::read_polyline_csv(req.text); !pts) throw UsageError(pts.error().message);
  }
  if (name == "scan") {
    // Likewise the plan and the output folder (the daemon checks them again).
    auto c = control::parse_command(1, req.name, req.args, req.text);
    runtime::load_scan_plan(*c);
    if (!c->points_error.empty()) throw UsageError("ctl scan: " + c->points_error);
  }
  return req;
}

void run_command(const CtlArgs& a, Context& ctx) {
  const std::string& name = a.words[0];
  const io::CommandRequest req = checked_request(a);
  if (!(a.timeout_s > 0) || !std::isfinite(a.timeout_s)) throw UsageError("--timeout-s must be a positive number");
  if (!(a.wait_timeout_s > 0) || !std::isfinite(a.wait_timeout_s)) {
    throw UsageError("--wait-timeout-s must be a positive number");
  }
  const bool recording = !a.record.empty();
  if (recording && !std::ofstream(a.record, std::ios::trunc)) throw UsageError("cannot write " + a.record);

  auto bus = open_bus(lcm_url_of(a));
  auto client = make_client(*bus);
  io::CommandWaitOptions opt;
  opt.ack_timeout_s = a.timeout_s;
  opt.wait_done = a.wait || recording;
  opt.done_timeout_s = a.wait_timeout_s;
  std::vector<io::RecordRow> rows;
  g_interrupted.store(false);
  opt.cancel = &g_interrupted;
  std::optional<InterruptGuard> guard;
  if (opt.wait_done) guard.emplace();
  auto r = client->send(req, opt, 0, recording ? &rows : nullptr);
  guard.reset();
  if (!r) throw std::runtime_error(r.error().message);
  if (r->outcome == io::CommandOutcome::interrupted) r->reason = stop_after_interrupt(*client, *r, a.timeout_s);

  print_json({{"id", r->id},
              {"command", r->name},
              {"accepted", r->accepted},
              {"done", r->done},
              {"succeeded", r->succeeded},
              {"reason", r->reason},
              {"error_mm", r->error_mm},
              {"elapsed_s", r->elapsed_s},
              {"instance_id", r->instance_id}});
  ctx.exit_code = io::exit_status(r->outcome);
  if (recording) {
    if (auto w = io::write_record_csv(a.record, rows); !w) {
      std::cerr << "cdpr: ctl " << name << ": " << one_line(w.error().message) << "\n";
      if (ctx.exit_code == 0) ctx.exit_code = 1;
    }
  }
  if (ctx.exit_code != 0) {
    std::string what;
    switch (r->outcome) {
      case io::CommandOutcome::refused: what = "refused: "; break;
      case io::CommandOutcome::failed: what = "failed: "; break;
      default: break;
    }
    std::string m = "cdpr: ctl ";
    m.append(name).append(": ").append(what).append(one_line(r->reason.empty() ? std::string("no reason given") : r->reason));
    std::cerr << m << "\n";
  }
}

}  // namespace

void add_ctl_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<CtlArgs>();
  CLI::App* cmd = app.add_subcommand(
      "ctl",
      "Command the cdpr-servod daemon over LCM and wait for its acknowledgement.\n"
      "  COMMAND: home | goto X Y | line X1 Y1 X2 Y2 | circle CX CY R | square CX CY SIDE |\n"
      "           path FILE.csv | stop | estop | clear | calibrate [POSES] | verify [POSES [SEED]] |\n"
      "           scan PLAN.csv --out DIR | status\n"
      "  (scan: per section a goto of the scan head, per view the rotary axis turned and a frame of the\n"
      "   head camera written into DIR with PLAN.csv of the camera-measured offsets, for cdpr scan reconstruct)\n"
      "  (goto, line, circle, square and path take an optional last SPEED, mm/s, at most motion.max_speed_mm_s)\n"
      "  Prints one JSON line {id, command, accepted, done, succeeded, reason, error_mm, elapsed_s,\n"
      "  instance_id: the answering daemon's, random per start}\n"
      "  (status: the latest CDPR_STATE and CDPR_HEALTH). Exit 0 accepted (--wait: succeeded),\n"
      "  1 refused, failed or interrupted (Ctrl-C while waiting sends stop), 2 bad arguments (nothing sent),\n"
      "  3 no acknowledgement / completion in time, or the daemon stopped publishing or restarted (2 s).");
  cmd->add_option("--config", a->config, "config file, for lcm.url (default: config/default.yaml if present)");
  cmd->add_option("--lcm-url", a->lcm_url, "LCM URL (default: $LCM_DEFAULT_URL, else the config's lcm.url)");
  cmd->add_option("--timeout-s", a->timeout_s, "wait this long for the acknowledgement (status: for telemetry)")
      ->capture_default_str();
  cmd->add_flag("--wait", a->wait, "wait until the command is done; exit 1 if it failed");
  cmd->add_option("--wait-timeout-s", a->wait_timeout_s, "with --wait: wait this long for completion")
      ->capture_default_str();
  cmd->add_option("--record", a->record,
                  "write the camera's effector measurements while the command runs to this CSV (implies --wait)");
  cmd->add_option("--out", a->out, "scan: the output folder (new or empty; complete or absent when the scan ends)");
  cmd->add_option("command", a->words, "COMMAND ARGS... (negative numbers are fine; or put -- before them)")
      ->required();
  cmd->callback([a, &ctx] {
    if (a->words.empty()) throw UsageError("ctl: give a COMMAND");
    if (a->words[0] == "status") {
      run_status(*a, ctx);
    } else {
      run_command(*a, ctx);
    }
  });
}

}  // namespace cdpr::cli
