// cdpr-servod [--config FILE] [--lcm-url URL] [--state-dir DIR] [--rt-priority N] [--version]: the
// vision-servo daemon. The main thread blocks SIGTERM/SIGINT in every thread and waits for them
// with sigtimedwait, feeds systemd's watchdog only while the control loop's heartbeat moves,
// sends READY once the threads run and STATUS once a second. SIGTERM or SIGINT: STOPPING, the
// motion is stopped in order, the threads end, exit 0. Start-up failures: one line, exit 1
// (bad arguments or config: exit 2).
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "cdpr/config/config.hpp"
#include "cdpr/core/clock.hpp"
#include "cdpr/core/yaml_reader.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/runtime/daemon.hpp"
#include "cdpr/runtime/systemd_notify.hpp"

namespace {

// Until SIGTERM or SIGINT: the watchdog fed while the control loop's heartbeat moves, STATUS
// once a second.
void serve(cdpr::runtime::Daemon& daemon, const cdpr::runtime::SystemdNotifier& notifier, const sigset_t& signals) {
  // Feed period: half of WatchdogSec (0: no watchdog, then only STATUS once a second).
  const double feed_s = notifier.watchdog_feed_period_s();
  std::uint64_t last_beat = daemon.control_heartbeat();
  double next_feed = cdpr::monotonic_now_s();
  double next_status = cdpr::monotonic_now_s();
  for (;;) {
    timespec wait{0, 50'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &wait);
    if (sig == SIGTERM || sig == SIGINT) break;
    const double t = cdpr::monotonic_now_s();
    if (feed_s > 0 && t >= next_feed) {
      next_feed = t + feed_s;
      // Fed only while the control loop ticks: a stalled loop lets the watchdog expire, and
      // systemd restarts the daemon.
      const std::uint64_t beat = daemon.control_heartbeat();
      if (beat != last_beat) (void)notifier.watchdog();
      last_beat = beat;
    }
    if (t >= next_status) {
      next_status = t + 1.0;
      (void)notifier.status(daemon.status_line());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cdpr-servod: the cdpr-servo vision-servo daemon (camera, vision, control, grbl link, LCM)"};
  std::string config_path = "/etc/cdpr-servo/config.yaml";
  std::string lcm_url;
  std::string state_dir;
  int rt_priority = 0;
  double stall_after_s = 0;
  app.set_version_flag("--version", std::string("cdpr-servod ") + CDPR_VERSION, "print the version and exit");
  app.add_option("--config", config_path, "config file")->capture_default_str();
  app.add_option("--lcm-url", lcm_url, "LCM URL (else $LCM_DEFAULT_URL, else the config's lcm.url)");
  app.add_option("--state-dir", state_dir,
                 "where an applied calibration (calibration.yaml) is stored (else $CDPR_STATE_DIR; none: memory only)");
  app.add_option("--rt-priority", rt_priority, "SCHED_FIFO priority of the control thread (the link thread one below), 1-99 (0: normal)")
      ->check(CLI::Range(0, 99));
  app.add_option("--debug-stall-control-after-s", stall_after_s, "test hook: the control loop stalls after S seconds")
      ->group("");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  cdpr::Config cfg;
  try {
    cfg = cdpr::load_config(config_path);
  } catch (const std::exception& e) {
    std::cerr << "cdpr-servod: " << e.what() << "\n";
    return 2;
  }
  if (state_dir.empty()) {
    if (const char* env = std::getenv("CDPR_STATE_DIR")) state_dir = env;
  }

  // Signals go to sigtimedwait in this thread only: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  cdpr::runtime::DaemonOptions options;
  options.lcm_url = cdpr::io::select_lcm_url(lcm_url, cfg.lcm.url);
  options.state_dir = state_dir;
  options.realtime_priority = rt_priority;
  options.stall_control_after_s = stall_after_s;
  auto daemon = cdpr::runtime::Daemon::create(cfg, options);
  if (!daemon) {
    std::cerr << "cdpr-servod: " << daemon.error().message << "\n";
    return 1;
  }
  if (auto r = (*daemon)->start(); !r) {
    std::cerr << "cdpr-servod: " << r.error().message << "\n";
    return 1;
  }
  const cdpr::runtime::SystemdNotifier notifier;
  std::cerr << "cdpr-servod: running on " << options.lcm_url;
  if (!(*daemon)->sim_port().empty()) std::cerr << " (simulated board on " << (*daemon)->sim_port() << ")";
  std::cerr << std::endl;
  (void)notifier.ready();

  serve(**daemon, notifier, signals);
  (void)notifier.stopping();
  (void)notifier.status("stopping: motion stopped in order");
  (*daemon)->shutdown(10.0);
  std::cerr << "cdpr-servod: stopped" << std::endl;
  return 0;
}
