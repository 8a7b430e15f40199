// One daemon per robot (internal to the daemon's start-up): the state directory is locked, and
// an LCM URL on which another daemon already publishes is refused. The serial port is locked by
// SerialPort itself. Each refusal names the other instance so the user knows what to stop.
// Threads: the main thread, before the daemon's threads start.
#pragma once

#include <cstdint>
#include <string>

#include "cdpr/core/result.hpp"
#include "cdpr/io/file_lock.hpp"

namespace cdpr::runtime {

/// Locks `state_dir`/cdpr-servod.lock (creating the folder if needed) and writes this daemon's
/// pid, instance id and LCM URL into it. Fails when another process holds it.
Result<io::FileLock> lock_state_dir(const std::string& state_dir, std::int64_t instance_id, const std::string& lcm_url);

/// Listens on a udpm `url` for `listen_s` on its own short-lived bus: a daemon's state or health
/// heard there means another daemon runs on this URL (a live one publishes state at 200 Hz).
/// Other providers (memq, file) are not shared between processes and are not checked: opening a
/// file:// URL a second time could truncate a log.
Result<void> check_lcm_url_unused(const std::string& url, double listen_s);

}  // namespace cdpr::runtime
