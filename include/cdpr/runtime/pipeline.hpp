// The daemon's frame path as data (DESIGN.md "The daemon's threads and data flow"): the frame
// pool and the capture -> vision ring, the vision -> control latest measurement, the camera's
// status slot, the queues to and from the telemetry thread, and the counters the health message
// reports. Every hand-over is lock-free and allocation-free (SPSC ring / queues, triple
// buffers, relaxed atomics); strings are built only on the telemetry thread.
// The stages that run on it: runtime/capture_stage.hpp, vision_stage.hpp, control_stage.hpp.
// Threads: each member names its one writer and its one reader.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "cdpr/control/controller.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/runtime/latency.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/runtime/spsc_ring.hpp"
#include "cdpr/runtime/telemetry_samples.hpp"
#include "cdpr/runtime/thread_stats.hpp"
#include "cdpr/runtime/triple_buffer.hpp"

namespace cdpr::runtime {

struct Pipeline {
  /// `pool`: the frame buffers; two of them stay outside the ring (the one being captured and
  /// the one being measured). `control_period_s`: the control loop's nominal period.
  Pipeline(std::unique_ptr<io::FramePool> frame_pool, double control_period_s);

  std::unique_ptr<io::FramePool> pool;
  SpscRing<std::uint32_t> frames;                 ///< capture -> vision (frame handles)
  std::atomic<std::uint64_t> frames_ready{0};     ///< capture bumps and notifies per pushed frame
  TripleBuffer<control::EffectorMeasurement> measurement;  ///< vision -> control
  TripleBuffer<io::SourceStatus> camera;          ///< capture -> telemetry
  SpscQueue<LandmarksSample> landmarks{64};       ///< vision -> telemetry
  SpscQueue<StateSample> states{512};             ///< control -> telemetry
  SpscQueue<AckSample> acks{128};                 ///< control -> telemetry
  SpscQueue<CalibrationSample> calibrations{8};   ///< control -> telemetry
  SpscQueue<control::ControllerCommand> commands{64};      ///< telemetry -> control
  /// telemetry -> control: the drift monitor's self-calibration (calibration.self_calibration: apply)
  SpscQueue<calib::GeometryCalibration> self_calibrations{2};
  /// Per frame handle: when the capture thread pushed it (written before the push, read after
  /// the pop: the ring orders them).
  std::array<std::int64_t, io::FramePool::kMaxBuffers> handed_ns{};
  SpscQueue<FrameTimes> frame_times{64};          ///< vision -> telemetry (latency breakdown)

  // Counters for the health message (relaxed: statistics, not synchronisation).
  std::atomic<std::uint64_t> frames_captured{0};
  std::atomic<std::uint64_t> frames_corrupt{0};
  std::atomic<std::uint64_t> frames_processed{0};
  std::atomic<std::uint64_t> frames_partial{0};   ///< decoded only under the tracking windows
  std::atomic<std::uint64_t> landmarks_dropped{0};
  std::atomic<std::uint64_t> states_dropped{0};
  std::atomic<std::uint64_t> heartbeat{0};  ///< control ticks (the watchdog is fed while it moves)
  std::atomic<int> mode{0};                 ///< the controller's Mode
  ThreadStats capture_stats{0};
  ThreadStats vision_stats{0};
  ThreadStats control_stats;
  ThreadStats latency_stats{0};  ///< frame capture -> the state message that used it
};

}  // namespace cdpr::runtime
