// The daemon's state shared by its threads (runtime/daemon.hpp). Each thread's loop lives in
// its own file: daemon_capture.cpp (capture + vision), daemon_control.cpp, daemon_lcm.cpp.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "cdpr/control/controller.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/daemon.hpp"
#include "cdpr/runtime/link_proxy.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/runtime/spsc_ring.hpp"
#include "cdpr/runtime/thread_stats.hpp"
#include "cdpr/runtime/triple_buffer.hpp"
#include "cdpr/vision/detector.hpp"
#include "daemon_samples.hpp"

namespace cdpr {
class GrblSim;
class GrblLink;
class SimRobot;
}  // namespace cdpr

namespace cdpr::runtime {

/// A status string written by one thread and read by others (rare; a mutex is fine here).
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
  std::unique_ptr<GrblSim> sim_board;
  std::unique_ptr<SimRobot> sim_robot;

  // Hardware and bus.
  std::unique_ptr<GrblLink> link;
  std::unique_ptr<io::FrameSource> source;
  std::unique_ptr<io::Bus> bus;
  SharedText camera_status{};
  std::atomic<std::uint64_t> camera_reopens{0};

  // Pipeline.
  std::unique_ptr<io::FramePool> pool;
  std::unique_ptr<SpscRing<std::uint32_t>> frames;  // capture -> vision
  std::atomic<std::uint64_t> frames_ready{0};       // bumped and notified per pushed frame
  TripleBuffer<EffectorMeasurement> measurement;    // vision -> control
  SpscQueue<LandmarksSample> landmarks{64};         // vision -> lcm
  SpscQueue<StateSample> states{512};               // control -> lcm
  SpscQueue<AckSample> acks{128};                   // control -> lcm
  SpscQueue<CalibrationSample> calibrations{8};     // control -> lcm
  SpscQueue<ControllerCommand> commands{64};        // lcm -> control
  LinkChannel link_channel{};
  std::optional<vision::LandmarkDetector> detector;

  // Counters (health).
  std::atomic<std::uint64_t> frames_captured{0};
  std::atomic<std::uint64_t> frames_corrupt{0};
  std::atomic<std::uint64_t> frames_processed{0};
  std::atomic<std::uint64_t> landmarks_dropped{0};
  std::atomic<std::uint64_t> states_dropped{0};
  std::atomic<std::uint64_t> heartbeat{0};
  std::atomic<int> mode{0};
  SharedText link_status{};
  ThreadStats capture_stats{0};
  ThreadStats vision_stats{0};
  ThreadStats control_stats;
  ThreadStats link_stats{0.001};
  ThreadStats lcm_stats{0};
  ThreadStats latency_stats{0};  // frame capture -> state message that used it

  // Lifecycle.
  std::atomic<bool> stop_pipeline{false};  // capture, vision, link, lcm end
  std::atomic<bool> stop_control{false};   // control ends (after motion stopped)
  std::atomic<bool> shutdown_requested{false};
  std::atomic<bool> control_done{false};
  std::thread capture_thread, vision_thread, control_thread, link_thread, lcm_thread;
  std::int64_t start_ns = 0;

  void run_capture();  // capture thread
  void run_vision();   // vision thread
  void run_control();  // control thread
  void run_link();     // link thread
  void run_lcm();      // lcm thread
  void join_all();
};

/// The simulated board's true effector pose now (sim mode; any thread).
Eigen::Vector2d sim_true_pose(Daemon::Impl& d);

}  // namespace cdpr::runtime
