// A whole motion run at the loop rate, blocking: MotionLoop::start() then tick() on a
// FixedRateLoop until the run ends (done, stopped, fault), `cancel` becomes true (then: stop)
// or timeout_s passes (then: stop, and an error). For `cdpr board` and the link tests; the
// daemon ticks the controller from its own control thread instead.
// Threads: the calling thread is the control thread for the run.
#pragma once

#include <atomic>
#include <span>
#include <string>

#include "cdpr/control/motion_loop.hpp"
#include "cdpr/runtime/fixed_rate_loop.hpp"

namespace cdpr::runtime {

struct MotionRunReport {
  control::MotionLoopState state = control::MotionLoopState::idle;
  bool completed = false;  ///< every segment executed and the board at rest
  std::string error;       ///< why not, one line
  control::LinkFault fault = control::LinkFault::none;
  control::MotionTrack track;
  control::LinkStats link;
  LoopStats loop;
};

/// `segments` must stay alive until the call returns.
MotionRunReport run_motion(control::MotionLoop& loop, std::span<const control::CableSegment> segments, double timeout_s,
                           const std::atomic<bool>* cancel = nullptr);

}  // namespace cdpr::runtime
