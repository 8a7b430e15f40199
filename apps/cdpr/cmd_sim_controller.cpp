// `cdpr sim controller [--config FILE] [--rx-buffer N] [--classic] [--link PATH]`: a simulated
// four-axis grbl board on a pseudo-terminal. Prints the device path (first stdout line), then
// serves until SIGINT/SIGTERM; any grbl host (`cdpr board --port PATH ...`, a G-code sender) can
// talk to it. With --link, PATH is a stable symlink to the pty, and signals pull the cable:
// SIGUSR1 unplugs (the symlink goes), SIGUSR2 plugs back in, SIGHUP plugs back in after a power
// cycle (position 0, banner unasked); the new pty's path is printed on stdout.
#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "command.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/sim/grbl_sim.hpp"

namespace cdpr::cli {

namespace {

std::atomic<bool> g_quit{false};
std::atomic<int> g_plug{0};  // 1 unplug, 2 plug back in, 3 plug back in after a power cycle
extern "C" void on_controller_signal(int) { g_quit.store(true); }
extern "C" void on_plug_signal(int sig) { g_plug.store(sig == SIGUSR1 ? 1 : sig == SIGUSR2 ? 2 : 3); }

void serve_plug_requests(sim::GrblSim& sim) {
  const int what = g_plug.exchange(0);
  if (what == 1) {
    sim.unplug();
    std::cerr << "cdpr sim controller: unplugged\n";
  } else if (what >= 2) {
    if (auto r = sim.replug(what == 3); !r) {
      std::cerr << "cdpr sim controller: " << r.error().message << "\n";
      return;
    }
    std::cout << sim.port_path() << std::endl;
    std::cerr << "cdpr sim controller: plugged back in" << (what == 3 ? " after a power cycle" : "") << " on "
              << sim.port_path() << "\n";
  }
}

struct ControllerArgs {
  std::string config = "config/sim.yaml";
  int rx_buffer = 0;
  bool classic = false;
  std::string link;
};

}  // namespace

void add_sim_controller_command(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<ControllerArgs>();
  CLI::App* cmd = sim_subcommand(app).add_subcommand(
      "controller", "Simulated 4-axis grbl board on a pty: prints the device path, serves until Ctrl-C");
  cmd->add_option("--config", a->config, "config file (robot, drives, board, sim sections)")->capture_default_str();
  cmd->add_option("--rx-buffer", a->rx_buffer, "RX buffer size the board reports (usable = size - 1)");
  cmd->add_flag("--classic", a->classic, "behave like classic grbl 1.1h (128-byte RX, 15 blocks)");
  cmd->add_option("--link", a->link,
                  "stable symlink to the pty; then SIGUSR1 unplugs, SIGUSR2 plugs back in, SIGHUP after a power cycle");
  cmd->callback([a, &ctx] {
    const Config cfg = load_config(a->config);
    auto model = RobotModel::create(cfg.robot, cfg.drives);
    if (!model) throw UsageError(a->config + ": " + model.error().message);
    SimBoardConfig sb = cfg.sim.board;
    if (a->classic) sb.classic = true;
    if (a->rx_buffer != 0) {
      if (a->rx_buffer < 64 || a->rx_buffer > 65536) throw UsageError("--rx-buffer must be 64..65536");
      sb.rx_buffer_bytes = a->rx_buffer;
    }
    sim::GrblSimOptions o = sim::grbl_sim_options(sb, &*model, &cfg.board);
    o.seed = cfg.sim.seed;
    o.link_path = a->link;
    auto sim = sim::GrblSim::start(o);
    if (!sim) throw std::runtime_error(sim.error().message);
    g_quit = false;
    auto old_int = std::signal(SIGINT, on_controller_signal);
    auto old_term = std::signal(SIGTERM, on_controller_signal);
    if (!a->link.empty()) {
      for (int sig : {SIGUSR1, SIGUSR2, SIGHUP}) std::signal(sig, on_plug_signal);
    }
    std::cout << (*sim)->port_path() << std::endl;
    std::cerr << "cdpr sim controller: " << (sb.classic ? "classic grbl 1.1h" : "grblHAL") << " on "
              << (*sim)->port_path() << " (Ctrl-C to stop)\n";
    while (!g_quit.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      serve_plug_requests(**sim);
    }
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    ctx.exit_code = 0;
  });
}

}  // namespace cdpr::cli
