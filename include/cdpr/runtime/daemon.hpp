// cdpr-servod's wiring (DESIGN.md "The daemon's threads and data flow"): a capture thread
// (FrameSource -> pooled YCbCr frame -> SPSC ring, oldest dropped and counted when vision is
// behind), a vision thread (LandmarkDetector, tracking -> latest measurement in a triple buffer,
// landmarks to the lcm thread), the control thread (fixed rate: commands, Controller::tick,
// state samples, watchdog heartbeat; its worker thread solves calibrations and writes their
// files), the link thread (the grbl board behind LinkProxy) and the lcm thread (commands in with
// acknowledgements, telemetry out, health once a second). The main thread (apps/cdpr-servod)
// handles signals and systemd. Stages and hand-overs: runtime/pipeline.hpp, docs/ARCHITECTURE.md.
//
// With `board.port: sim` the board is the simulated grbl board on a pseudo-terminal (the link
// talks to it through the real pty) and the robot behind it is sim/SimRobot with the hidden true
// geometry; `capture.source: sim` renders that robot's true pose as camera frames.
// Threads: create/start/shutdown/join from the main thread; the accessors from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "cdpr/config/config.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::runtime {

struct DaemonOptions {
  std::string lcm_url;     ///< the URL to use (already chosen by select_lcm_url)
  /// Where an applied calibration (calibration.yaml) and its samples CSV are written; "" =
  /// kept in memory only.
  std::string state_dir;
  /// Test hook: the control loop stops ticking this long after start (0 = never), so the
  /// watchdog path can be tested.
  double stall_control_after_s = 0;
  /// SCHED_FIFO priority of the control thread (1-99); 0 = normal scheduling.
  int realtime_priority = 0;
};

class Daemon {
 public:
  /// Opens the bus, brings the board up (or starts the simulated one) and opens the frame
  /// source. Fails with a one-line reason (nothing is left running).
  static Result<std::unique_ptr<Daemon>> create(const Config& cfg, const DaemonOptions& options);
  ~Daemon();  ///< shutdown() and join() if still running
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Starts the threads.
  Result<void> start();
  /// Orderly stop: motion stopped (feed hold, flush), then every thread ends. Blocks until done
  /// or timeout_s (then the threads are told to end anyway).
  void shutdown(double timeout_s = 10.0);

  /// Increases with every control tick (the watchdog is fed only while it moves).
  std::uint64_t control_heartbeat() const;
  /// One line for systemd's STATUS= ("moving, 29.8 fps, link ok, camera ok").
  std::string status_line() const;
  /// The board's pty when the board is simulated ("" otherwise).
  std::string sim_port() const;

  struct Impl;

 private:
  explicit Daemon(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdpr::runtime
