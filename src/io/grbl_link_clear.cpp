// GrblLink: clearing a latched fault as a state machine that poll() advances (grbl_link.hpp:
// begin_clear_fault()). The daemon's link thread steps every millisecond, so the clear may not
// wait inside a step: each phase sends what it needs, and the following poll()s check whether
// the answer came, whether a fault latched, or whether the phase's deadline passed -- in that
// order, as the blocking wait_for() does, so outcomes and reasons are the blocking clear's.
#include <ctime>

#include "cdpr/io/grbl_link.hpp"

namespace cdpr::io {

using control::LinkFault;

namespace {

constexpr char kReset = 0x18;

}  // namespace

Result<void> GrblLink::clear_fault() {
  begin_clear_fault();
  while (true) {
    if (auto outcome = take_clear_outcome()) return *outcome;
    poll();  // every phase has a deadline: this ends
    if (auto outcome = take_clear_outcome()) return *outcome;
    timespec ts{0, 1'000'000};
    nanosleep(&ts, nullptr);
  }
}

void GrblLink::begin_clear_fault() {
  if (clear_phase_ != ClearPhase::none) return;  // one clear at a time: its outcome answers this too
  clear_outcome_.reset();
  if (!port_.is_open()) {
    clear_outcome_ = fail("grbl link: the port is gone (" + snap_.fault_reason + "); waiting for it to come back");
    return;
  }
  clear_shown_fault_ = snap_.fault;
  clear_shown_reason_ = snap_.fault_reason;
  // A reset we sent (emergency stop, stop sequence) must have completed first.
  if (stop_phase_ != StopPhase::none || expect_welcome_) {
    if (stop_phase_ == StopPhase::hold_sent) {
      stop_phase_ = StopPhase::reset_sent;
      expect_welcome_ = true;
      (void)write_realtime(kReset);
    }
    clear_saved_fault_ = snap_.fault;
    snap_.fault = LinkFault::none;  // let the board's answers through
    start_clear_phase(ClearPhase::stop_reset);
  } else {
    begin_fault_reset();
  }
  update_snapshot();
}

void GrblLink::start_clear_phase(ClearPhase phase) {
  clear_phase_ = phase;
  clear_deadline_s_ = now_s() + board_.response_timeout_s;
  if (phase == ClearPhase::status || phase == ClearPhase::status_after_unlock) {
    clear_mark_ = snap_.stats.status_reports;
    next_poll_s_ = 0;  // ask for a status right away
  }
}

std::optional<Result<void>> GrblLink::clear_wait(bool done) const {
  if (done) return Result<void>{};
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  if (now_s() > clear_deadline_s_) {
    return fail("timed out after " + std::to_string(board_.response_timeout_s) + " s");
  }
  return std::nullopt;
}

void GrblLink::advance_clear() {
  bool done = false;
  switch (clear_phase_) {
    case ClearPhase::none: return;
    case ClearPhase::stop_reset: done = stop_phase_ == StopPhase::none && !expect_welcome_; break;
    case ClearPhase::fault_reset: done = !expect_welcome_; break;
    case ClearPhase::status:
    case ClearPhase::status_after_unlock: done = snap_.stats.status_reports > clear_mark_; break;
    case ClearPhase::unlock: done = command_reply_.has_value() || banners_ != clear_mark_; break;
    case ClearPhase::unlock_reject: done = command_reply_.has_value(); break;
  }
  if (auto r = clear_wait(done)) end_clear_phase(std::move(*r));
}

void GrblLink::end_clear_phase(Result<void> r) {
  switch (clear_phase_) {
    case ClearPhase::none: return;
    case ClearPhase::stop_reset:
    case ClearPhase::fault_reset:
      if (snap_.fault == LinkFault::none && !(r && clear_phase_ == ClearPhase::fault_reset)) snap_.fault = clear_saved_fault_;
      if (!r) {
        // The reset went unanswered (a silent board drops what it receives): forget it, so the
        // next clear sends a reset of its own instead of waiting for this one's welcome forever.
        // A welcome that still comes reads as a reset of the board's own: a fault a clear ends.
        expect_welcome_ = false;
        stop_phase_ = StopPhase::none;
        return finish_clear(fail("grbl link: board did not come back after reset: " + r.error().message));
      }
      if (clear_phase_ == ClearPhase::stop_reset) return begin_fault_reset();
      return begin_status_check();
    case ClearPhase::status:
      if (!r) return restore_fault_and_fail("grbl link: status report: " + r.error().message);
      if (status_.state == GrblState::alarm) return begin_unlock();
      break;
    case ClearPhase::unlock: return end_unlock(std::move(r));
    case ClearPhase::unlock_reject:
      command_seq_ = 0;
      return restore_fault_and_fail("grbl link: unlock ($X) failed: '$X' rejected: error:" +
                                    std::to_string(clear_reject_code_) + " (" + grbl_error_text(clear_reject_code_) + ")");
    case ClearPhase::status_after_unlock:
      if (!r) return restore_fault_and_fail("grbl link: status report: " + r.error().message);
      break;
  }
  need_preamble_ = true;
  holding_ = false;
  finish_clear({});
}

// grbl waits for a reset after a critical alarm ("[MSG:Reset to continue]"); a reset while idle
// or in alarm is harmless, so one is always given (alarm, unasked reset, silence) before the
// status check.
void GrblLink::begin_fault_reset() {
  if (snap_.fault != LinkFault::alarm && snap_.fault != LinkFault::board_reset && snap_.fault != LinkFault::no_response) {
    return begin_status_check();
  }
  expect_welcome_ = true;
  if (auto w = write_realtime(kReset); !w) return finish_clear(fail("grbl link: " + w.error().message));
  clear_saved_fault_ = snap_.fault;
  snap_.fault = LinkFault::none;
  first_unanswered_poll_s_ = -1;
  start_clear_phase(ClearPhase::fault_reset);
}

void GrblLink::begin_status_check() {
  clear_saved_fault_ = snap_.fault;
  clear_saved_reason_ = snap_.fault_reason;
  snap_.fault = LinkFault::none;
  snap_.fault_reason.clear();
  discard_all();
  start_clear_phase(ClearPhase::status);
}

// `$X` as command() sends it (counted and matched; a reset meanwhile flushed it), not waited for.
void GrblLink::begin_unlock() {
  if (snap_.fault != LinkFault::none) {
    return restore_fault_and_fail("grbl link: unlock ($X) failed: grbl link fault: " + snap_.fault_reason);
  }
  if (!drained()) return restore_fault_and_fail("grbl link: unlock ($X) failed: grbl link: busy streaming; command '$X' refused");
  command_reply_.reset();
  if (auto pushed = push_line("$X", false); !pushed) {
    return restore_fault_and_fail("grbl link: unlock ($X) failed: " + pushed.error().message);
  }
  command_seq_ = next_seq_ - 1;
  start_clear_phase(ClearPhase::unlock);
  clear_mark_ = banners_;
}

void GrblLink::end_unlock(Result<void> r) {
  command_seq_ = 0;
  if (r && !command_reply_) r = fail("the board reset while it was pending");
  if (!r) {
    discard_all();
    return restore_fault_and_fail("grbl link: unlock ($X) failed: '$X': " + r.error().message);
  }
  if (!command_reply_->first) {
    clear_reject_code_ = command_reply_->second;
    // grblHAL keeps rejecting G-code after an error until an empty line clears it.
    if (auto p = push_line("", false); p) {
      command_seq_ = next_seq_ - 1;
      command_reply_.reset();
      return start_clear_phase(ClearPhase::unlock_reject);
    }
    clear_phase_ = ClearPhase::unlock_reject;
    return end_clear_phase({});
  }
  start_clear_phase(ClearPhase::status_after_unlock);
}

void GrblLink::restore_fault_and_fail(std::string message) {
  snap_.fault = clear_saved_fault_;
  snap_.fault_reason = clear_saved_reason_;
  finish_clear(fail(std::move(message)));
}

void GrblLink::finish_clear(Result<void> r) {
  clear_phase_ = ClearPhase::none;
  clear_outcome_ = std::move(r);
  update_snapshot();
}

}  // namespace cdpr::io
