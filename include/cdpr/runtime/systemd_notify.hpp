// The daemon's side of systemd's notify protocol (Type=notify): READY=1 once running,
// WATCHDOG=1 from the control loop (so a stalled loop makes systemd restart the daemon),
// STATUS=... for `systemctl status`, STOPPING=1 on orderly shutdown. Through libsystemd's
// sd_notify; outside systemd (no NOTIFY_SOCKET) every call is a successful no-op.
// Threads: any (sd_notify is a single sendmsg); the watchdog interval is read once at start.
#pragma once

#include <string_view>

#include "cdpr/core/result.hpp"

namespace cdpr::runtime {

class SystemdNotifier {
 public:
  /// Reads WATCHDOG_USEC/WATCHDOG_PID (sd_watchdog_enabled) once.
  SystemdNotifier();

  /// Each returns true if systemd was told, false if not running under systemd.
  Result<bool> ready() const;
  Result<bool> watchdog() const;
  Result<bool> status(std::string_view text) const;
  Result<bool> stopping() const;

  /// WatchdogSec of the unit in seconds, 0 if the watchdog is off.
  double watchdog_interval_s() const { return watchdog_interval_s_; }
  /// How often to send WATCHDOG=1: half the interval (systemd's recommendation), 0 if off.
  double watchdog_feed_period_s() const { return watchdog_interval_s_ / 2.0; }

 private:
  Result<bool> send(std::string_view state) const;
  double watchdog_interval_s_ = 0.0;
};

}  // namespace cdpr::runtime
