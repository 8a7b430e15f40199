// `cdpr board --config FILE --port DEVICE [--baud N] info | settings [--write] | move X Y |
//  run line|circle|square|path ...`: bring up a grbl 1.1 board (grbl, grblHAL, FluidNC, or
// `cdpr sim controller`) from the shell. Every subcommand prints one JSON line; exit status 0 on
// success, 1 when the board faults or settings still differ, 2 for bad arguments or input.
#include <atomic>
#include <cmath>
#include <csignal>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/control/motion_loop.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/control/trajectory.hpp"
#include "cdpr/io/grbl_link.hpp"
#include "cdpr/io/grbl_settings.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/motion_run.hpp"

namespace cdpr::cli {

namespace {

std::atomic<bool> g_board_interrupted{false};
extern "C" void on_board_signal(int) { g_board_interrupted.store(true); }

struct BoardArgs {
  std::string config = "config/default.yaml";
  std::string port;
  int baud = 0;
  bool write = false;
  std::vector<double> pose;
  std::vector<double> line, circle, square;
  std::string path_file;
  double timeout_s = 600;
};

struct Session {
  Config cfg;
  RobotModel model;
  std::unique_ptr<io::GrblLink> link;
};

Session open_session(const BoardArgs& a) {
  Config cfg = load_config(a.config);
  if (!a.port.empty()) cfg.board.port = a.port;
  if (a.baud != 0) cfg.board.baud = a.baud;
  if (cfg.board.port == "sim") {
    throw UsageError(a.config + ": board.port is 'sim' (the daemon's simulated board); give --port DEVICE "
                     "(`cdpr sim controller` prints one)");
  }
  auto model = RobotModel::create(cfg.robot, cfg.drives);
  if (!model) throw UsageError(a.config + ": " + model.error().message);
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  if (!link) throw std::runtime_error(link.error().message);  // the board, not the arguments: exit 1
  return Session{std::move(cfg), std::move(*model), std::move(*link)};
}

nlohmann::json arr(const auto& v, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

MotorSteps steps_of_axes(const RobotModel& m, const std::array<double, 4>& axis_mm) { return m.steps_for_axis_mm(axis_mm); }

CableLengths lengths_of_axes(const RobotModel& m, const std::array<double, 4>& axis_mm) {
  return m.lengths_for_steps(steps_of_axes(m, axis_mm));
}

nlohmann::json info_json(const io::GrblLink& link, const std::string& port) {
  const io::GrblBoardInfo& i = link.info();
  const control::LinkSnapshot& s = link.snapshot();
  return {{"port", port},
          {"welcome", i.welcome},
          {"firmware", i.firmware},
          {"version", i.version},
          {"grblhal", i.grblhal},
          {"info", i.info_lines},
          {"axes", i.axes},
          {"planner_blocks", i.planner_blocks ? nlohmann::json(*i.planner_blocks) : nlohmann::json()},
          {"reported_rx_bytes", i.reported_rx_bytes ? nlohmann::json(*i.reported_rx_bytes) : nlohmann::json()},
          {"rx_buffer_bytes", i.rx_buffer_bytes},
          {"rx_buffer_source", i.rx_buffer_source},
          {"state", to_string(link.last_status().state)},
          {"alarm", s.board_alarm},
          {"machine_position_mm", arr(s.reported_axis_mm, 4)}};
}

// Plans `path` from where the board is now, streams it, and prints the JSON report.
void stream(Session& s, control::Path path, const BoardArgs& a, Context& ctx) {
  const control::LinkSnapshot& snap = s.link->snapshot();
  if (snap.board_alarm) throw UsageError("board is in alarm: unlock it first (board.unlock_on_startup or $X)");
  const MotorSteps now_steps = steps_of_axes(s.model, snap.reported_axis_mm);
  const ForwardResult here = s.model.forward(s.model.lengths_for_steps(now_steps));
  if (!here.converged) throw UsageError("cannot tell where the effector is from the board's position");
  auto traj = control::Trajectory::plan(s.model, s.cfg.motion, control::with_approach(here.pose_mm, path));
  if (!traj) throw UsageError("refused before moving: " + traj.error().message);

  g_board_interrupted = false;
  auto old_int = std::signal(SIGINT, on_board_signal);
  auto old_term = std::signal(SIGTERM, on_board_signal);
  control::MotionLoop loop(*s.link, s.cfg.control);
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj->segments(), a.timeout_s, &g_board_interrupted);
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);

  const CableLengths commanded = s.model.lengths_for_steps(traj->end_steps());
  const MotorSteps reported_steps = steps_of_axes(s.model, rep.track.reported_axis_mm);
  std::array<std::int64_t, 4> diff{};
  for (std::size_t i = 0; i < 4; ++i) diff[i] = reported_steps[i] - traj->end_steps()[i];
  const CableLengths reported = lengths_of_axes(s.model, rep.track.reported_axis_mm);
  const control::LinkStats& l = rep.link;
  nlohmann::json j = {
      {"ok", rep.completed},
      {"error", rep.completed ? nlohmann::json() : nlohmann::json(rep.error)},
      {"state", to_string(rep.state)},
      {"fault", to_string(rep.fault)},
      {"path", traj->path().name},
      {"length_mm", traj->length_mm()},
      {"segments", traj->segments().size()},
      {"planned_duration_s", traj->duration_s()},
      {"elapsed_s", rep.track.elapsed_s},
      {"end_pose_mm", arr(traj->path().end_mm(), 2)},
      {"commanded_lengths_mm", arr(commanded, 4)},
      {"commanded_steps", arr(traj->end_steps(), 4)},
      {"reported_position_mm", arr(rep.track.reported_axis_mm, 4)},
      {"reported_lengths_mm", arr(reported, 4)},
      {"reported_steps", arr(reported_steps, 4)},
      {"difference_steps", arr(diff, 4)},
      {"link",
       {{"lines_sent", l.lines_sent}, {"acks_ok", l.acks_ok}, {"acks_error", l.acks_error},
        {"unmatched_acks", l.unmatched_acks}, {"discarded_lines", l.discarded_lines},
        {"garbled_lines", l.garbled_lines}, {"peak_bytes_in_flight", l.peak_bytes_in_flight},
        {"rx_buffer_bytes", l.rx_buffer_bytes}, {"status_reports", l.status_reports}}},
      {"loop",
       {{"rate_hz", rep.loop.rate_hz}, {"ticks", rep.loop.ticks}, {"overruns", rep.loop.overruns},
        {"late_p50_us", rep.loop.late_percentile_s(50) * 1e6}, {"late_p99_us", rep.loop.late_percentile_s(99) * 1e6},
        {"late_max_us", rep.loop.max_late_s * 1e6}}}};
  print_json(j);
  ctx.exit_code = rep.completed ? 0 : 1;
  if (!rep.completed) std::cerr << "cdpr: board: " << traj->path().name << " failed: " << one_line(rep.error) << "\n";
}

Eigen::Vector2d finite_point(double x, double y, const char* what) {
  if (!std::isfinite(x) || !std::isfinite(y)) throw UsageError(std::string(what) + " must be finite numbers");
  return Eigen::Vector2d(x, y);
}

control::Path need(Result<control::Path> p) {
  if (!p) throw UsageError(p.error().message);
  return std::move(*p);
}

/// `board settings`: $100-$133 against the robot model, and with --write the differing ones fixed.
void board_settings(const BoardArgs& a, Context& ctx) {
  Session s = open_session(a);
  auto actual = s.link->read_settings();
  if (!actual) throw std::runtime_error(actual.error().message);
  const auto expected = io::expected_grbl_settings(s.model, s.cfg.board, s.link->info().grblhal);
  auto checks = io::check_grbl_settings(expected, *actual);
  nlohmann::json written = nlohmann::json::array();
  if (a.write) {
    for (const auto& c : checks) {
      if (c.matches || !c.actual) continue;
      const std::string line = io::format_grbl_setting(c.number, c.expected);
      if (auto r = s.link->command(line); !r) throw std::runtime_error("writing " + line + ": " + r.error().message);
      written.push_back(line);
    }
    actual = s.link->read_settings();
    if (!actual) throw std::runtime_error(actual.error().message);
    checks = io::check_grbl_settings(expected, *actual);
  }
  nlohmann::json list = nlohmann::json::array();
  int differ = 0;
  for (const auto& c : checks) {
    if (!c.matches) ++differ;
    list.push_back({{"setting", "$" + std::to_string(c.number)},
                    {"name", c.name},
                    {"expected", c.expected},
                    {"actual", c.actual ? nlohmann::json(*c.actual) : nlohmann::json()},
                    {"matches", c.matches}});
  }
  print_json({{"ok", differ == 0}, {"differences", differ}, {"written", written}, {"settings", list}});
  ctx.exit_code = differ == 0 ? 0 : 1;
}

/// `board run line|circle|square|path`.
void add_run_commands(CLI::App& cmd, const std::shared_ptr<BoardArgs>& a, Context& ctx) {
  CLI::App* run = cmd.add_subcommand("run", "stream a trajectory open-loop and report where the board ended");
  run->add_option("--timeout-s", a->timeout_s, "stop the run after this long")->capture_default_str();
  run->require_subcommand(1);
  CLI::App* line = run->add_subcommand("line", "line X0 Y0 X1 Y1 (mm), reached from the current pose");
  line->add_option("points", a->line, "X0 Y0 X1 Y1")->expected(4)->required();
  line->callback([a, &ctx] {
    const Eigen::Vector2d p0 = finite_point(a->line[0], a->line[1], "line start");
    const Eigen::Vector2d p1 = finite_point(a->line[2], a->line[3], "line end");
    Session s = open_session(*a);
    stream(s, control::make_line(p0, p1), *a, ctx);
  });
  CLI::App* circle = run->add_subcommand("circle", "circle CX CY R (mm)");
  circle->add_option("circle", a->circle, "CX CY R")->expected(3)->required();
  circle->callback([a, &ctx] {
    const Eigen::Vector2d c = finite_point(a->circle[0], a->circle[1], "centre");
    if (!std::isfinite(a->circle[2]) || a->circle[2] <= 0) throw UsageError("radius must be a positive number");
    control::Path p = need(control::make_circle(c, a->circle[2]));
    Session s = open_session(*a);
    stream(s, p, *a, ctx);
  });
  CLI::App* square = run->add_subcommand("square", "square CX CY SIDE (mm), axis-aligned");
  square->add_option("square", a->square, "CX CY SIDE")->expected(3)->required();
  square->callback([a, &ctx] {
    const Eigen::Vector2d c = finite_point(a->square[0], a->square[1], "centre");
    if (!std::isfinite(a->square[2]) || a->square[2] <= 0) throw UsageError("side must be a positive number");
    control::Path p = need(control::make_square(c, a->square[2]));
    Session s = open_session(*a);
    stream(s, p, *a, ctx);
  });
  CLI::App* path = run->add_subcommand("path", "polyline from a CSV file (header x_mm,y_mm)");
  path->add_option("file", a->path_file, "CSV file")->required();
  path->callback([a, &ctx] {
    auto pts = control::read_polyline_csv(a->path_file);
    if (!pts) throw UsageError(pts.error().message);
    control::Path p = need(control::make_polyline(*pts));
    Session s = open_session(*a);
    stream(s, p, *a, ctx);
  });
}

}  // namespace

void add_board_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<BoardArgs>();
  CLI::App* cmd = app.add_subcommand("board", "Bring up a grbl 1.1 motion board: info, settings, move, run");
  cmd->add_option("--config", a->config, "config file")->capture_default_str();
  cmd->add_option("--port", a->port, "serial device (default: board.port of the config)");
  cmd->add_option("--baud", a->baud, "baud rate (default: board.baud)");
  cmd->require_subcommand(1);

  CLI::App* info = cmd->add_subcommand("info", "welcome line, $I, axes, RX buffer size, state");
  info->callback([a, &ctx] {
    Session s = open_session(*a);
    print_json(info_json(*s.link, s.cfg.board.port));
    ctx.exit_code = 0;
  });

  CLI::App* settings = cmd->add_subcommand("settings", "compare $100-$133 with the robot model (--write: fix them)");
  settings->add_flag("--write", a->write, "write the settings that differ");
  settings->callback([a, &ctx] { board_settings(*a, ctx); });

  CLI::App* move = cmd->add_subcommand("move", "move the effector to X Y (mm) in a straight line");
  move->add_option("pose", a->pose, "X Y in mm")->expected(2)->required();
  move->add_option("--timeout-s", a->timeout_s, "stop the run after this long")->capture_default_str();
  move->callback([a, &ctx] {
    const Eigen::Vector2d target = finite_point(a->pose[0], a->pose[1], "pose");
    Session s = open_session(*a);
    control::Path p = control::make_line(target, target);
    p.name = "move";
    stream(s, p, *a, ctx);
  });

  add_run_commands(*cmd, a, ctx);
}

}  // namespace cdpr::cli
