#include "cdpr/runtime/motion_run.hpp"

#include "cdpr/io/frame_source.hpp"

namespace cdpr::runtime {

namespace {

double now_s() { return static_cast<double>(io::monotonic_now_ns()) * 1e-9; }

MotionRunReport report(const control::MotionLoop& loop, std::string error) {
  MotionRunReport rep;
  rep.state = loop.state();
  rep.completed = loop.state() == control::MotionLoopState::done;
  rep.error = std::move(error);
  rep.fault = loop.link().snapshot().fault;
  rep.track = loop.track();
  rep.link = loop.link().snapshot().stats;
  return rep;
}

}  // namespace

MotionRunReport run_motion(control::MotionLoop& loop, std::span<const control::CableSegment> segments, double timeout_s,
                           const std::atomic<bool>* cancel) {
  FixedRateLoop rate(loop.control().loop_rate_hz);
  if (auto r = loop.start(segments); !r) {
    MotionRunReport rep = report(loop, r.error().message);
    rep.completed = false;
    rep.track = {};
    return rep;
  }
  const double t0 = now_s();
  bool timed_out = false;
  bool cancelled = false;
  double fault_since_s = -1;
  std::string stuck;
  const control::MotionLink& link = loop.link();
  while (true) {
    rate.wait_next();
    const double now = now_s();
    if (!cancelled && cancel && cancel->load()) {
      cancelled = true;
      loop.request_stop();
    }
    if (!timed_out && now - t0 > timeout_s) {
      timed_out = true;
      loop.request_stop();
    }
    loop.tick(now);
    rate.work_done();
    const control::MotionLoopState state = loop.state();
    if (state == control::MotionLoopState::done || state == control::MotionLoopState::stopped) break;
    // After a fault the link may still be bringing the board to rest (hold, then reset): keep
    // servicing it until that is over (a silent board ends it through the response timeout).
    if (state == control::MotionLoopState::fault && !link.snapshot().stop_in_progress) break;
    if (state == control::MotionLoopState::fault && fault_since_s < 0) fault_since_s = now;
    if (fault_since_s >= 0 && now - fault_since_s > 30.0) break;
    // A stop that cannot complete (board gone quiet) ends as a fault through the link's timeout.
    if (timed_out && now - t0 > timeout_s + 30.0) {
      stuck = "motion loop: stop did not complete";
      break;
    }
  }
  MotionRunReport rep = report(loop, stuck.empty() ? loop.error() : stuck);
  if (timed_out && rep.error.empty()) rep.error = "motion run timed out after " + std::to_string(timeout_s) + " s; stopped";
  if (cancelled && rep.error.empty() && !rep.completed) rep.error = "cancelled; stopped";
  rep.loop = rate.stats();
  return rep;
}

}  // namespace cdpr::runtime
