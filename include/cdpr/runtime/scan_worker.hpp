// The profile scan's worker (`cdpr ctl scan`, runtime/scan_sequencer.hpp): grabs the head
// camera's frame for a view and writes it into the scan's output folder, off the control thread.
// The folder is built in a hidden sibling (".NAME.partial") and renamed whole when the scan ends
// (commit), removed when it fails or is stopped (abort): a scan's folder is complete or absent.
// Requests and outcomes go through SPSC queues; the work runs on the worker's own thread
// (`cdpr-scan`), or inside post() when built unthreaded (tests).
// Threads: post()/collect() from the control thread only.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "cdpr/control/controller.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/scan/scan_options.hpp"

namespace cdpr::runtime {

/// Control thread -> worker. No allocation for grab, commit and abort (`text` stays empty).
struct ScanRequest {
  enum class Kind : std::uint8_t { begin, grab, commit, abort };
  Kind kind = Kind::grab;
  std::uint64_t job = 0;
  int index = 0;                 ///< grab: the plan row
  double nominal_offset_mm = 0;  ///< the plan's section offset
  double measured_offset_mm = 0; ///< the section offset measured by the robot camera (at rest)
  double offset_sigma_mm = 0;    ///< its standard error
  double lateral_mm = 0;         ///< the head's measured distance from the axis line
  /// The axis's displacement in the laser plane that follows (-lateral along scan.lateral_in_plane).
  double shift_x_mm = 0;
  double shift_y_mm = 0;
  int offset_frames = 0;         ///< camera frames averaged
  double angle_deg = 0;          ///< the plan's view angle
  double reported_angle_deg = 0; ///< where the board says the rotary axis is
  std::string text;              ///< begin: the plan file and the output folder, a line each
};

/// Worker -> control thread.
struct ScanOutcome {
  std::uint64_t job = 0;
  ScanRequest::Kind kind = ScanRequest::Kind::grab;
  int index = 0;
  bool ok = false;
  std::string error;  ///< one line, when !ok
};

/// One grey head-camera frame.
struct ScanImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> gray;  ///< row-major, stride = width
  /// capture sim: the view's truth (section offset, head off the axis line, rotary angle),
  /// written to scan.csv beside the measured values; NaN otherwise.
  double true_offset_mm = std::numeric_limits<double>::quiet_NaN();
  double true_lateral_mm = std::numeric_limits<double>::quiet_NaN();
  double true_angle_deg = std::numeric_limits<double>::quiet_NaN();
};

/// The head camera: the frame of the view `at` describes (blocking; the worker's thread).
using ScanCaptureFn = std::function<Result<ScanImage>(const ScanRequest& at)>;

/// The scan.capture sources that need no simulator: a folder of images (one per grab, in name
/// order) or a V4L2 device (a path under /dev/). Fails with one line when it cannot be opened.
Result<ScanCaptureFn> open_scan_capture(const std::string& capture);

/// scan.capture sim: the head's view rendered (sim/scan_render.hpp, scan.sim_solid with a noisy
/// sensor) at the simulator's true effector pose and true rotary angle, read when the frame is
/// grabbed: the section offset and the head's distance from the axis line (which moves the
/// object in the laser plane's x) follow from the true pose by the scan section's geometry.
ScanCaptureFn sim_scan_capture(const ScanConfig& cfg, std::function<Eigen::Vector2d()> true_pose_mm,
                               std::function<double()> true_angle_deg);

/// A scan command's plan into cmd.points (offset mm, angle deg per row) or cmd.points_error
/// (the plan unreadable or empty, the output folder neither new nor empty); other commands are
/// left alone. File I/O: the daemon's lcm thread, never the control thread.
void load_scan_plan(control::ControllerCommand& cmd);

class ScanWorker {
 public:
  ScanWorker(ScanCaptureFn capture, bool threaded = true);
  ~ScanWorker();
  ScanWorker(const ScanWorker&) = delete;
  ScanWorker& operator=(const ScanWorker&) = delete;

  /// Hands a request over; false when the queue is full (the caller retries on its next tick).
  bool post(const ScanRequest& r);
  /// The next outcome, if one is ready (no allocation when none is).
  bool collect(ScanOutcome& out);

 private:
  struct Job;
  void run();
  ScanOutcome carry_out(const ScanRequest& r);
  /// begin: the plan read again (its image names), the output folder checked, the hidden sibling made.
  Result<void> begin_job(const ScanRequest& r);
  /// commit: PLAN.csv (measured offsets, shifts) and scan.csv written, the folder renamed into place.
  Result<void> commit_job(const ScanRequest& r);

  ScanCaptureFn capture_;
  bool threaded_;
  SpscQueue<ScanRequest> requests_{64};
  SpscQueue<ScanOutcome> outcomes_{64};
  std::unique_ptr<Job> job_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> posted_{0};
  std::thread thread_;
};

}  // namespace cdpr::runtime
