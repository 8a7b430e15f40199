// Carries out a Controller's requests (control/controller.hpp) off the control thread: the
// geometry solve and the atomic file writes, in the order they were made, on a worker thread
// this object owns. Outcomes come back through a lock-free queue into the next tick's
// ControllerInput. `threaded = false` does the work inside post() instead (tests that step
// simulated time: the outcome is then ready on the next tick, however long the solve took).
// Threads: post()/collect() from the control thread only; the destructor finishes what was
// posted, then joins.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <thread>

#include "cdpr/control/controller.hpp"
#include "cdpr/runtime/spsc_queue.hpp"

namespace cdpr::runtime {

class ControllerWorker {
 public:
  explicit ControllerWorker(bool threaded = true);
  ~ControllerWorker();
  ControllerWorker(const ControllerWorker&) = delete;
  ControllerWorker& operator=(const ControllerWorker&) = delete;

  /// Hands over what tick() asked for (nothing happens for empty requests; no allocation).
  void post(control::ControllerRequests&& requests);
  /// Moves the outcomes that are ready into `in` (no allocation, no lock when there are none).
  void collect(control::ControllerInput& in);

  struct Outcome {
    std::optional<control::RequestOutcome<calib::GeometryCalibration>> solved;
    std::optional<control::RequestOutcome<void>> written;
  };
  /// The work itself (any thread): solve, then the samples CSV, then the calibration file.
  static Outcome carry_out(control::ControllerRequests& requests);

 private:
  void run();

  bool threaded_;
  SpscQueue<control::ControllerRequests> jobs_{16};
  SpscQueue<Outcome> outcomes_{16};
  std::optional<Outcome> local_;  ///< inline outcome, or the refusal of a job that did not fit
  Outcome popped_;
  std::atomic<std::uint64_t> posted_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// One Controller::tick() driven through `worker`: the outcomes that are ready go in with `in`
/// (now_s and latest set by the caller), the requests tick() makes go to the worker.
const control::ControllerStatus& tick_controller(control::Controller& ctl, ControllerWorker& worker,
                                                control::ControllerInput& in);

}  // namespace cdpr::runtime
