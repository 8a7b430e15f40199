// cdpr: the command line for everything a user does by hand (git-style subcommands).
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "cdpr/core/yaml_reader.hpp"

namespace cdpr::cli {
// Invalid UTF-8 (a file name in another encoding) is replaced, not thrown: one odd name must not
// end a batch.
void print_json(const nlohmann::json& j) {
  std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n" << std::flush;
}

std::string one_line(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}
}  // namespace cdpr::cli

int main(int argc, char** argv) {
  using namespace cdpr::cli;
  CLI::App app{"cdpr: detect, calibrate, plan, bring up a board and command the cdpr-servo daemon"};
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
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << "\n";
    return 0;
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cdpr: " << e.what() << " (try --help)\n";
    return 2;
  } catch (const cdpr::ConfigError& e) {
    std::cerr << "cdpr: " << e.what() << "\n";
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "cdpr: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdpr: " << one_line(e.what()) << "\n";
    return 1;
  }
  return ctx.exit_code;
}
