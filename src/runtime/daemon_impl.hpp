// The daemon's state shared by its threads (runtime/daemon.hpp). The frame path's hand-overs
// and counters are the Pipeline (runtime/pipeline.hpp); each thread's body lives in its own
// file: capture_stage.cpp, vision_stage.cpp, control_thread.cpp (ControlStage in
// control_stage.cpp), link_thread.cpp, telemetry_thread.cpp.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "cdpr/io/file_lock.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/daemon.hpp"
#include "cdpr/runtime/image_tap.hpp"
#include "cdpr/runtime/link_proxy.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/runtime/scan_worker.hpp"
#include "cdpr/runtime/thread_stats.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::io {
class GrblLink;
}  // namespace cdpr::io
namespace cdpr::sim {
class GrblSim;
class SimRobot;
}  // namespace cdpr::sim

namespace cdpr::runtime {

/// A status text written by one thread and read by others, off the frame path: the link
/// thread on a state change, the telemetry thread when the camera status changed; read by the
/// telemetry thread and systemd's STATUS= line. A mutex is fine here.
class SharedText {
 public:
  void set(std::string s) {
    std::lock_guard<std::mutex> lock(m_);
    if (s != text_) text_ = std::move(s);
  }
  std::string get() const {
    std::lock_guard<std::mutex> lock(m_);
    return text_;
  }

 private:
  mutable std::mutex m_;
  std::string text_;
};

/// Names the calling thread (`top -H`, profilers); at most 15 characters.
void name_this_thread(const char* name);
/// SCHED_FIFO `priority` for the calling thread (0: leave it); refused: a warning on stderr.
void raise_priority(const char* thread, int priority);
/// nice +10 for the calling thread (the image and scan workers: never before the frame path,
/// the link or the simulated board).
void lower_this_threads_priority();

struct Daemon::Impl {
  Impl(const Config& c, const DaemonOptions& o);
  ~Impl();

  Config cfg;
  DaemonOptions options;
  /// Random per start, > 0, in every state, ack and health message: clients tell this daemon
  /// from a second one or from its own restart.
  const std::int64_t instance_id;
  std::optional<RobotModel> model;

  // Simulated robot (board.port: sim).
  std::unique_ptr<sim::GrblSim> sim_board;
  std::unique_ptr<sim::SimRobot> sim_robot;
  std::int64_t sim_start_ns = 0;  ///< when the simulated robot started: sim.faults' clock

  // Hardware and bus.
  std::unique_ptr<io::GrblLink> link;
  std::unique_ptr<io::FrameSource> source;
  std::optional<io::FileLock> state_lock;  // held for the daemon's life: one per state directory
  std::unique_ptr<io::Bus> bus;

  // The frame path (capture -> vision -> control, and the telemetry queues).
  std::unique_ptr<Pipeline> pipe;
  LinkChannel link_channel{};
  std::optional<vision::LandmarkDetector> detector;
  std::unique_ptr<ImageTap> image_tap;  ///< vision -> image thread; null when lcm.image_rate_hz is 0
  /// The head camera of `scan` commands (scan.capture); empty: they are refused.
  ScanCaptureFn scan_capture;

  // Off the frame path.
  SharedText camera_text{};  ///< the camera status as text (telemetry thread)
  SharedText link_status{};
  /// What start-up found on the board (its position adopted, or reset); the link thread shows
  /// it beside the link state until the board is lost.
  std::string link_start_note;
  std::atomic<std::uint32_t> link_reopens{0};  ///< the port reopened after it vanished
  ThreadStats link_stats{0.001};
  ThreadStats lcm_stats{0};

  // Lifecycle.
  std::atomic<bool> stop_pipeline{false};  // capture, vision, link, lcm end
  std::atomic<bool> stop_control{false};   // control ends (after motion stopped)
  std::atomic<bool> shutdown_requested{false};
  std::atomic<bool> control_done{false};
  std::thread capture_thread, vision_thread, control_thread, link_thread, lcm_thread, image_thread;
  std::int64_t start_ns = 0;

  void run_capture();    // capture thread (capture_stage.cpp)
  void run_vision();     // vision thread (vision_stage.cpp)
  void run_control();    // control thread (control_thread.cpp)
  void run_link();       // link thread (link_thread.cpp)
  void run_telemetry();  // lcm thread (telemetry_thread.cpp)
  void run_image();      // image thread (image_thread.cpp)
  void join_all();
};

/// "at (x, y) mm": the pose the board's reported position means in `model` (any thread).
std::string board_pose_text(const RobotModel& model, const control::LinkSnapshot& s);

/// The simulated board's true effector pose now (sim mode; any thread: the camera's frames and
/// the lcm thread's CDPR_SIM_TRUTH).
Eigen::Vector2d sim_true_pose(Daemon::Impl& d);

}  // namespace cdpr::runtime
