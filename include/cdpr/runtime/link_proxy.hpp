// The control thread's MotionLink when the board is serviced by its own link thread (DESIGN.md):
// LinkProxy (control side) forwards every call as a numbered request through a bounded SPSC
// queue; LinkService (link side) executes them in order on the real link (GrblLink), polls it
// and publishes its snapshot through a triple buffer, stamped with how many requests it has
// executed. The proxy's view is conservative until the link has caught up: a request not yet
// executed counts as pending (drained() is false, queue space shrinks), a stop not yet executed
// shows as a stop in progress, an emergency stop as a latched fault at once. A clear never
// blocks either thread: begin_clear_fault() sends the request, the link thread runs the real
// link's clear through its poll()s (the requests after it wait their turn), and
// take_clear_outcome() gives the answer -- or, after `clear_timeout_s` without one, a refusal to
// send clear again. clear_fault() is the blocking form (it waits for that outcome).
// Threads: LinkProxy on the control thread, LinkService on the link thread; no allocation on
// either side while streaming (strings are assigned into reused capacity).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

#include "cdpr/control/motion_link.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/runtime/triple_buffer.hpp"

namespace cdpr::runtime {

struct LinkRequest {
  enum class Kind : std::uint8_t { move, wait_idle, rotary, feed_hold, resume, stop, emergency_stop, clear_fault };
  Kind kind = Kind::move;
  std::uint64_t sequence = 0;  ///< 1, 2, ... in the order the proxy made them
  std::array<double, kCables> axis_mm{};  ///< rotary: the angle, deg, in [0]
  double feed_mm_min = 0;                 ///< rotary: deg/min
};

/// What the link thread publishes after each service round.
struct LinkReport {
  control::LinkSnapshot snapshot;
  std::size_t queue_space = 0;       ///< the real link's queue_space()
  bool drained = false;              ///< the real link's drained()
  std::uint64_t executed = 0;        ///< sequence of the last request executed
  std::uint64_t moves_executed = 0;  ///< move, rotary and wait_idle requests executed
  std::uint64_t clear_sequence = 0;  ///< sequence of the last clear_fault executed ...
  bool clear_ok = false;             ///< ... and its outcome
  std::string clear_error;
};

/// The shared part: owned by the daemon, referenced by both sides.
class LinkChannel {
 public:
  explicit LinkChannel(std::size_t request_capacity = 256) : requests_(request_capacity) {}
  SpscQueue<LinkRequest>& requests() { return requests_; }
  TripleBuffer<LinkReport>& reports() { return reports_; }

 private:
  SpscQueue<LinkRequest> requests_;
  TripleBuffer<LinkReport> reports_;
};

class LinkProxy final : public control::MotionLink {
 public:
  /// `clear_timeout_s`: how long a clear waits for the link thread's answer.
  LinkProxy(LinkChannel& channel, double clear_timeout_s);

  void poll() override;
  Result<void> queue_move(const std::array<double, kCables>& axis_mm, double feed_mm_min) override;
  Result<void> queue_wait_idle() override;
  Result<void> queue_rotary_move(double angle_deg, double feed_deg_min) override;
  std::size_t queue_space() const override;
  bool drained() const override;
  void feed_hold() override;
  void resume() override;
  void stop() override;
  void emergency_stop() override;
  Result<void> clear_fault() override;
  void begin_clear_fault() override;
  std::optional<Result<void>> take_clear_outcome() override;
  const control::LinkSnapshot& snapshot() const override { return view_; }

 private:
  bool push(LinkRequest::Kind kind, const std::array<double, kCables>& axis_mm = {}, double feed_mm_min = 0);
  void refresh_view();

  LinkChannel& channel_;
  double clear_timeout_s_;
  LinkReport last_{};
  std::uint64_t pushed_ = 0;          // sequence of the last request pushed
  std::uint64_t moves_pushed_ = 0;    // move and wait_idle requests pushed
  std::uint64_t last_stop_seq_ = 0;   // sequence of the last stop pushed
  std::uint64_t last_estop_seq_ = 0;  // ... emergency stop
  std::uint64_t clear_seq_ = 0;       // ... the clear awaiting its answer (0: none)
  std::chrono::steady_clock::time_point clear_deadline_{};
  control::LinkSnapshot view_;
};

/// Link-thread side: executes the requests on the real link and publishes reports.
class LinkService {
 public:
  LinkService(LinkChannel& channel, control::MotionLink& link) : channel_(channel), link_(link) {}
  /// One round: execute waiting requests, poll the link, publish a report. Returns the number
  /// of requests executed.
  int service_once();

 private:
  LinkChannel& channel_;
  control::MotionLink& link_;
  std::uint64_t executed_ = 0;
  std::uint64_t moves_executed_ = 0;
  std::uint64_t clear_sequence_ = 0;
  bool clear_ok_ = false;
  std::string clear_error_;
  std::uint64_t clear_running_seq_ = 0;  ///< the clear the link is running (0: none)
  /// True while the link's clear runs; when it has ended, records its outcome first.
  bool clear_running();
};

}  // namespace cdpr::runtime
