// cdpr: the command line for everything a user does by hand (git-style subcommands).
#include <string>
#include <vector>

#include "command.hpp"

int main(int argc, char** argv) {
  using namespace cdpr::cli;
  CLI::App app{"cdpr: detect, calibrate, plan, bring up a board and command the cdpr-servo daemon", "cdpr"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("cdpr ") + CDPR_VERSION, "print the version and exit");
  Context ctx;
  add_kinematics_command(app, ctx);
  add_detect_command(app, ctx);
  add_calibrate_command(app, ctx);
  add_sim_render_command(app, ctx);
  add_board_command(app, ctx);
  add_sim_controller_command(app, ctx);
  add_ctl_command(app, ctx);
  add_report_command(app, ctx);
  add_camera_command(app, ctx);
  add_view_command(app, ctx);
  add_sim_render_scan_command(app, ctx);
  add_scan_command(app, ctx);
  std::vector<std::string> args(argv + (argc > 0 ? 1 : 0), argv + argc);
  return run_app(app, ctx, std::move(args));
}
