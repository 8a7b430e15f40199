// Shared plumbing of the `cdpr` subcommands: each command file adds itself to the app
// (registered in main.cpp) and reports its exit status through the context.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace cdpr::cli {

/// Bad arguments or unreadable input: a one-line message and exit status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Context {
  int exit_code = 0;
};

/// Parses `args` (without the program name) and runs the command chosen, mapping what it
/// throws to a one-line message on stderr and the exit status: 0 done (help included), 1 failed,
/// 2 bad arguments or input; otherwise the command's ctx.exit_code.
int run_app(CLI::App& app, Context& ctx, std::vector<std::string> args);
/// Prints one JSON document on one line (JSON Lines).
void print_json(const nlohmann::json& j);
/// `s` with its line breaks turned into spaces: every message on stderr is one line.
std::string one_line(std::string s);

void add_kinematics_command(CLI::App& app, Context& ctx);
void add_detect_command(CLI::App& app, Context& ctx);
/// The shared `cdpr sim` parent command (created by whichever sim command registers first).
CLI::App& sim_subcommand(CLI::App& app);
void add_sim_render_command(CLI::App& app, Context& ctx);
void add_calibrate_command(CLI::App& app, Context& ctx);
void add_board_command(CLI::App& app, Context& ctx);
void add_sim_controller_command(CLI::App& app, Context& ctx);
void add_ctl_command(CLI::App& app, Context& ctx);
void add_report_command(CLI::App& app, Context& ctx);
void add_camera_command(CLI::App& app, Context& ctx);
void add_view_command(CLI::App& app, Context& ctx);
void add_sim_render_scan_command(CLI::App& app, Context& ctx);
void add_scan_command(CLI::App& app, Context& ctx);

}  // namespace cdpr::cli
