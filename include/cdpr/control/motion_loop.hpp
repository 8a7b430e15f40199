// The motion control loop: streams a trajectory's cable-space segments to a MotionLink, one
// tick() per control period (control.loop_rate_hz; the caller owns the clock: runtime's
// FixedRateLoop in the daemon, runtime::run_motion for a blocking run), keeping the
// board's planner fed without overfilling it (the link counts the board's RX bytes; the loop
// keeps at most control.max_queued_lines queued on the host), and tracking the commanded, the
// planned and the reported positions.
// stop = feed hold, then flush (the link resets the board once it is at rest);
// emergency stop = immediate board reset and a latched fault that only clear_fault() removes.
// Threads: tick() on the control thread; request_*() from any thread (atomics).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <span>
#include <string>

#include "cdpr/control/control_options.hpp"
#include "cdpr/control/motion_link.hpp"
#include "cdpr/control/trajectory.hpp"

namespace cdpr::control {

enum class MotionLoopState { idle, streaming, finishing, stopping, done, stopped, fault };
const char* to_string(MotionLoopState s);

struct MotionTrack {
  std::size_t segments_total = 0;
  std::size_t segments_queued = 0;
  double elapsed_s = 0;                       ///< since start()
  std::array<double, kCables> planned_axis_mm{};    ///< where the plan says the axes are now
  std::array<double, kCables> commanded_axis_mm{};  ///< last target queued
  std::array<double, kCables> reported_axis_mm{};   ///< last position the board reported
  bool reported_valid = false;
  double max_lag_mm = 0;  ///< largest |planned - reported| seen on any axis (includes status latency)
  /// How far the board runs behind the plan, s: from each status report, the planned time at
  /// which the axes were where the board says they are (filtered; kept from run to run).
  double execution_lag_s = 0;
};

class MotionLoop {
 public:
  MotionLoop(MotionLink& link, const ControlConfig& control);

  /// Starts streaming; `segments` must stay alive until the run ends. Fails if not idle/ended.
  Result<void> start(std::span<const CableSegment> segments);
  /// One control tick at time now_s (seconds, any monotonic origin): no allocation, no blocking
  /// (a requested clear is begun on the link and its outcome taken on a later tick).
  void tick(double now_s);

  void request_stop() { stop_req_.store(true); }
  void request_emergency_stop() { estop_req_.store(true); }
  void request_clear_fault() { clear_req_.store(true); }

  MotionLoopState state() const { return state_; }
  const MotionTrack& track() const { return track_; }
  const std::string& error() const { return error_; }
  /// A requested clear is running on the link (its outcome not yet taken).
  bool clearing() const { return clearing_; }
  /// Clears that have ended (succeeded or not): their outcome is in state() and error().
  std::uint64_t clears_ended() const { return clears_ended_; }

  const MotionLink& link() const { return link_; }
  const ControlConfig& control() const { return control_; }

 private:
  void feed(double now_s);
  void update_track(double now_s);

  MotionLink& link_;
  ControlConfig control_;
  std::span<const CableSegment> segments_;
  MotionLoopState state_ = MotionLoopState::idle;
  MotionTrack track_;
  std::string error_;
  std::array<double, kCables> start_axis_mm_{};  ///< reported position at start()
  double start_s_ = -1;
  std::uint64_t status_at_drain_ = 0;
  std::uint64_t lag_status_seen_ = 0;  // status report count at the last lag update
  bool lag_valid_ = false;
  double lag_s_ = 0;
  void update_lag(double elapsed_s, std::size_t segment);
  bool wait_queued_ = false;
  std::atomic<bool> stop_req_{false};
  std::atomic<bool> estop_req_{false};
  std::atomic<bool> clear_req_{false};
  bool clearing_ = false;
  std::uint64_t clears_ended_ = 0;
};

}  // namespace cdpr::control
