#include "cdpr/runtime/link_proxy.hpp"

#include <algorithm>
#include <chrono>
#include <thread>
#include <utility>


namespace cdpr::runtime {

using control::LinkFault;
using control::LinkState;

LinkProxy::LinkProxy(LinkChannel& channel, double clear_timeout_s)
    : channel_(channel), clear_timeout_s_(clear_timeout_s) {
  refresh_view();
}

bool LinkProxy::push(LinkRequest::Kind kind, const std::array<double, kCables>& axis_mm, double feed_mm_min) {
  LinkRequest r;
  r.kind = kind;
  r.sequence = pushed_ + 1;
  r.axis_mm = axis_mm;
  r.feed_mm_min = feed_mm_min;
  if (!channel_.requests().try_push(r)) return false;
  pushed_ = r.sequence;
  if (kind == LinkRequest::Kind::move || kind == LinkRequest::Kind::wait_idle || kind == LinkRequest::Kind::rotary) {
    ++moves_pushed_;
  }
  if (kind == LinkRequest::Kind::stop) last_stop_seq_ = r.sequence;
  if (kind == LinkRequest::Kind::emergency_stop) last_estop_seq_ = r.sequence;
  refresh_view();
  return true;
}

void LinkProxy::refresh_view() {
  view_ = last_.snapshot;  // string members assign into reused capacity
  const std::uint64_t unexecuted_moves = moves_pushed_ - std::min(moves_pushed_, last_.moves_executed);
  view_.lines_pending += static_cast<std::size_t>(unexecuted_moves);
  const bool behind = pushed_ > last_.executed;
  if (behind && view_.state == LinkState::idle) view_.state = LinkState::running;
  if (last_stop_seq_ > last_.executed) {
    view_.stop_in_progress = true;
    if (view_.state != LinkState::fault) view_.state = LinkState::stopping;
  }
  if (last_estop_seq_ > last_.executed) {
    view_.state = LinkState::fault;
    view_.fault = LinkFault::emergency_stop;
    if (view_.fault_reason.empty()) view_.fault_reason = "emergency stop";
  }
}

void LinkProxy::poll() {
  if (channel_.reports().update()) last_ = *channel_.reports().read().value;
  refresh_view();
}

Result<void> LinkProxy::queue_move(const std::array<double, kCables>& axis_mm, double feed_mm_min) {
  if (view_.fault != LinkFault::none) return fail("link fault: " + view_.fault_reason);
  if (view_.stop_in_progress) return fail("link: stop in progress");
  if (queue_space() == 0 || !push(LinkRequest::Kind::move, axis_mm, feed_mm_min)) return fail("link: queue full");
  return {};
}

Result<void> LinkProxy::queue_wait_idle() {
  if (view_.fault != LinkFault::none) return fail("link fault: " + view_.fault_reason);
  if (queue_space() == 0 || !push(LinkRequest::Kind::wait_idle)) return fail("link: queue full");
  return {};
}

Result<void> LinkProxy::queue_rotary_move(double angle_deg, double feed_deg_min) {
  if (view_.fault != LinkFault::none) return fail("link fault: " + view_.fault_reason);
  if (view_.stop_in_progress) return fail("link: stop in progress");
  const std::array<double, kCables> target{angle_deg, 0, 0, 0};
  if (queue_space() == 0 || !push(LinkRequest::Kind::rotary, target, feed_deg_min)) return fail("link: queue full");
  return {};
}

std::size_t LinkProxy::queue_space() const {
  const std::uint64_t unexecuted_moves = moves_pushed_ - std::min(moves_pushed_, last_.moves_executed);
  const std::size_t link_space = last_.queue_space > unexecuted_moves ? last_.queue_space - unexecuted_moves : 0;
  const std::size_t ring_free = channel_.requests().capacity() - channel_.requests().size();
  // Keep room in the ring for stop / emergency stop requests.
  return std::min(link_space, ring_free > 4 ? ring_free - 4 : 0);
}

bool LinkProxy::drained() const { return pushed_ == last_.executed && last_.drained; }

void LinkProxy::feed_hold() { push(LinkRequest::Kind::feed_hold); }
void LinkProxy::resume() { push(LinkRequest::Kind::resume); }
void LinkProxy::stop() { push(LinkRequest::Kind::stop); }
void LinkProxy::emergency_stop() {
  // The ring keeps four slots for this; if even those are full the link thread is stuck and
  // retrying from the next tick is all that can be done.
  push(LinkRequest::Kind::emergency_stop);
}

void LinkProxy::begin_clear_fault() {
  clear_outcome_.reset();
  if (!push(LinkRequest::Kind::clear_fault)) {
    clear_outcome_ = fail("link: request queue full");
    return;
  }
  clear_seq_ = pushed_;
  clear_deadline_ = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                          std::chrono::duration<double>(clear_timeout_s_));
}

std::optional<Result<void>> LinkProxy::take_clear_outcome() {
  if (clear_outcome_) return std::exchange(clear_outcome_, std::nullopt);
  if (clear_seq_ == 0) return std::nullopt;
  if (last_.clear_sequence >= clear_seq_) {
    clear_seq_ = 0;
    if (last_.clear_ok) return Result<void>{};
    return fail(last_.clear_error.empty() ? std::string("clear fault failed") : last_.clear_error);
  }
  if (std::chrono::steady_clock::now() < clear_deadline_) return std::nullopt;
  clear_seq_ = 0;  // its answer, if it still comes, is not this clear's any more
  return fail("link thread did not answer the clear-fault request in time (busy reopening the board's port?): send clear again");
}

Result<void> LinkProxy::clear_fault() {
  begin_clear_fault();
  while (true) {
    poll();
    if (auto outcome = take_clear_outcome()) return *outcome;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// A clear runs in the link's poll()s: while it does, the requests after it wait (in the order
// they were made, as when the clear blocked the link thread).
bool LinkService::clear_running() {
  if (clear_running_seq_ == 0) return false;
  auto outcome = link_.take_clear_outcome();
  if (!outcome) return true;
  clear_ok_ = outcome->has_value();
  clear_error_ = clear_ok_ ? std::string() : outcome->error().message;
  clear_sequence_ = clear_running_seq_;
  executed_ = clear_running_seq_;
  clear_running_seq_ = 0;
  return false;
}

int LinkService::service_once() {
  int n = 0;
  LinkRequest r;
  while (!clear_running() && channel_.requests().try_pop(r)) {
    ++n;
    switch (r.kind) {
      case LinkRequest::Kind::move:
        ++moves_executed_;
        // A refused move latches a fault in the link (or it is stopping): the report shows it.
        (void)link_.queue_move(r.axis_mm, r.feed_mm_min);
        break;
      case LinkRequest::Kind::rotary:
        ++moves_executed_;
        // A refused rotary move (no rotary axis, fault): the scan sees the board not turn.
        (void)link_.queue_rotary_move(r.axis_mm[0], r.feed_mm_min);
        break;
      case LinkRequest::Kind::wait_idle:
        ++moves_executed_;
        (void)link_.queue_wait_idle();
        break;
      case LinkRequest::Kind::feed_hold: link_.feed_hold(); break;
      case LinkRequest::Kind::resume: link_.resume(); break;
      case LinkRequest::Kind::stop: link_.stop(); break;
      case LinkRequest::Kind::emergency_stop: link_.emergency_stop(); break;
      case LinkRequest::Kind::clear_fault:
        link_.begin_clear_fault();
        clear_running_seq_ = r.sequence;
        continue;  // executed once it has ended
    }
    executed_ = r.sequence;
  }
  link_.poll();
  (void)clear_running();  // a clear that ended in this poll is reported now
  LinkReport& out = channel_.reports().write_slot();
  out.snapshot = link_.snapshot();
  out.queue_space = link_.queue_space();
  out.drained = link_.drained();
  out.executed = executed_;
  out.moves_executed = moves_executed_;
  out.clear_sequence = clear_sequence_;
  out.clear_ok = clear_ok_;
  out.clear_error = clear_error_;
  channel_.reports().publish();
  return n;
}

}  // namespace cdpr::runtime
