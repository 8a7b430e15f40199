#include "cdpr/runtime/systemd_notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstring>
#include <string>

namespace cdpr::runtime {

SystemdNotifier::SystemdNotifier() {
  std::uint64_t usec = 0;
  // 0: keep WATCHDOG_USEC in the environment (children we might exec are not ours to feed).
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_interval_s_ = static_cast<double>(usec) * 1e-6;
}

Result<bool> SystemdNotifier::send(std::string_view state) const {
  const std::string s(state);
  const int r = sd_notify(0, s.c_str());
  if (r < 0) return fail("sd_notify(" + s.substr(0, s.find('=')) + ") failed: " + std::strerror(-r));
  return r > 0;
}

Result<bool> SystemdNotifier::ready() const { return send("READY=1"); }
Result<bool> SystemdNotifier::watchdog() const { return send("WATCHDOG=1"); }
Result<bool> SystemdNotifier::stopping() const { return send("STOPPING=1"); }

Result<bool> SystemdNotifier::status(std::string_view text) const {
  // One line: the protocol is newline-separated assignments, so a newline would end STATUS.
  std::string line(text);
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return send("STATUS=" + line);
}

}  // namespace cdpr::runtime
