// The `cdpr sim ...` parent command, shared by the simulator's subcommands (render,
// record-frames, controller, ...): whichever registers first creates it.
#include "command.hpp"

namespace cdpr::cli {

CLI::App& sim_subcommand(CLI::App& app) {
  try {
    return *app.get_subcommand("sim");
  } catch (const CLI::OptionNotFound&) {
    // not there yet: create it below
  }
  CLI::App* sim = app.add_subcommand("sim", "The simulator: rendered camera frames, simulated controller board");
  sim->require_subcommand(1);
  return *sim;
}

}  // namespace cdpr::cli
