// The control thread of the daemon (daemon_impl.hpp): a FixedRateLoop at control.loop_rate_hz
// driving the ControlStage, with the orderly shutdown and the stalled-loop test hook.
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "cdpr/runtime/control_stage.hpp"
#include "cdpr/runtime/fixed_rate_loop.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

// How long a `clear` waits for the link thread's answer (the control thread goes on ticking
// meanwhile; the clear is answered on the tick that sees the outcome): long enough for the
// board's reset and welcome. A link thread busy reopening a port answers later; the clear is
// refused as busy and can be sent again.
double clear_wait_s(double response_timeout_s) {
  constexpr double kMaxClearWaitS = 0.75;
  return std::min(response_timeout_s + 1.0, kMaxClearWaitS);
}

}  // namespace

// control thread
void Daemon::Impl::run_control() {
  name_this_thread("cdpr-control");
  raise_priority("control", options.realtime_priority);
  LinkProxy proxy(link_channel, clear_wait_s(cfg.board.response_timeout_s));
  // The controller starts from the board's reported position: wait for the link's first report.
  for (int i = 0; i < 2000 && !proxy.snapshot().position_valid && !stop_control.load(); ++i) {
    proxy.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ControlStage stage(cfg, *model, proxy, *pipe, options.state_dir, true, scan_capture);
  FixedRateLoop loop(cfg.control.loop_rate_hz);
  while (!stop_control.load(std::memory_order_relaxed)) {
    loop.wait_next();
    const std::int64_t t0 = io::monotonic_now_ns();
    if (options.stall_control_after_s > 0 && static_cast<double>(t0 - start_ns) * 1e-9 > options.stall_control_after_s) {
      // Test hook: a stalled control loop (no ticks, no heartbeat) until shutdown.
      if (shutdown_requested.load()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    stage.step(t0);
    if (shutdown_requested.load(std::memory_order_relaxed) && stage.shutdown_step(t0)) break;
    pipe->heartbeat.fetch_add(1, std::memory_order_relaxed);
    // The loop says whether the tick missed its deadline (a late wake-up too) and skips the
    // deadlines it missed: a stalled tick is not followed by a burst of catch-up ticks.
    const bool overran = loop.work_done();
    pipe->control_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9, overran);
  }
  control_done.store(true);
}

}  // namespace cdpr::runtime
