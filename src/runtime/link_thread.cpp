// The link thread of the daemon (daemon_impl.hpp): the real MotionLink (GrblLink) behind the
// LinkService at 1 kHz, its state and fault as the link status text. A port that vanished is
// reopened here with back-off (board.reopen); the fault stays latched (motion never resumes by
// itself) and the text says what came back: the board with its position, or a reset board.
#include <cstdio>
#include <utility>

#include "cdpr/core/clock.hpp"
#include "cdpr/io/grbl_link.hpp"
#include "cdpr/io/v4l2_camera.hpp"
#include "cdpr/runtime/fixed_rate_loop.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

using control::LinkFault;
using control::LinkSnapshot;
using control::LinkState;
using control::MotionLink;

namespace {

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

void log_line(const std::string& text) { std::fprintf(stderr, "cdpr-servod: %s\n", text.c_str()); }

}  // namespace

std::string board_pose_text(const RobotModel& model, const LinkSnapshot& s) {
  if (!s.position_valid) return "position unknown";
  const ForwardResult f = model.forward(model.lengths_for_steps(model.steps_for_axis_mm(s.reported_axis_mm)));
  if (!f.converged) return "position outside the model";
  char buf[64];
  std::snprintf(buf, sizeof buf, "at (%.3f, %.3f) mm", f.pose_mm.x(), f.pose_mm.y());
  return buf;
}

// A port that vanished, reopened with back-off (link thread only).
class LinkReopener {
 public:
  LinkReopener(Daemon::Impl& d, io::GrblLink& link)
      : d_(d), link_(link), backoff_(d.cfg.board.reopen_initial_s, d.cfg.board.reopen_factor, d.cfg.board.reopen_max_s) {}

  /// While the port is gone: schedules and makes reopen attempts. Returns true while it owns the
  /// status text (the board is lost).
  bool step(double now_s) {
    const LinkSnapshot& s = link_.snapshot();
    if (s.port_open) return false;
    if (next_s_ < 0) {
      why_ = s.fault_reason;
      schedule(now_s, "");
      return true;
    }
    if (now_s < next_s_) return true;
    attempted_ = true;
    auto r = link_.reopen();
    if (!r) {
      schedule(monotonic_now_s(), r.error().message);
      return true;
    }
    backoff_.reset();
    next_s_ = -1;
    note_ = r->board_reset ? "board back after a reset: not homed (" + r->evidence + ")"
                           : "board back: position adopted, " + board_pose_text(*d_.model, link_.snapshot());
    if (r->stopped_motion) note_ += "; it was still moving and was stopped";
    log_line(note_ + "; send clear");
    d_.link_reopens.store(link_.snapshot().reopens, std::memory_order_relaxed);
    return false;
  }
  /// True once after a step that made a reopen attempt (a blocking open and handshake).
  bool take_attempted() { return std::exchange(attempted_, false); }
  /// What the last reopen found (until the board is lost again), else "".
  const std::string& note() const { return note_; }
  void set_note(std::string n) { note_ = std::move(n); }

 private:
  void schedule(double now_s, const std::string& last_error) {
    const double delay = backoff_.on_failure();
    next_s_ = now_s + delay;
    note_.clear();
    std::string text = "board lost: " + why_ + "; reopening in " + seconds(delay);
    if (!last_error.empty()) text += " (last try: " + last_error + ")";
    d_.link_status.set(text);
    if (backoff_.consecutive_failures() <= 3 || delay >= d_.cfg.board.reopen_max_s) log_line(text);
  }

  Daemon::Impl& d_;
  io::GrblLink& link_;
  io::Backoff backoff_;
  double next_s_ = -1;
  bool attempted_ = false;
  std::string why_;
  std::string note_;
};

// link thread
void Daemon::Impl::run_link() {
  name_this_thread("cdpr-link");
  // Just below the control thread: the board's lines and status polls have deadlines of their
  // own (1 ms steps), and a busy machine preempting this thread shows as link overruns.
  raise_priority("link", options.realtime_priority > 1 ? options.realtime_priority - 1 : options.realtime_priority);
  LinkService service(link_channel, *link);
  LinkReopener reopener(*this, *link);
  reopener.set_note(link_start_note);
  FixedRateLoop loop(1000.0);
  LinkState last_state = LinkState::disconnected;
  LinkFault last_fault = LinkFault::protocol;
  std::string last_note;
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    loop.wait_next();
    const std::int64_t t0 = io::monotonic_now_ns();
    service.service_once();
    const bool lost = reopener.step(static_cast<double>(t0) * 1e-9);
    const LinkSnapshot& s = link->snapshot();
    if (!lost && (s.state != last_state || s.fault != last_fault || reopener.note() != last_note)) {
      // Rare (a state change): the text, and the mutex it is shared under, are fine here.
      last_state = s.state;
      last_fault = s.fault;
      last_note = reopener.note();
      std::string text = s.fault != LinkFault::none ? "fault: " : "";
      text.append(s.fault != LinkFault::none ? s.fault_reason : std::string(to_string(s.state)));
      if (!last_note.empty()) text.append("; ").append(last_note);
      link_status.set(std::move(text));
    } else if (lost) {
      last_state = LinkState::disconnected;
    }
    // A reopen attempt is not a loop step: the board was gone, so nothing else was due, and its
    // open and handshake take far longer than the 1 ms period (counted, every unplug would read
    // as missed deadlines). Its outcome is in link_status and link_reconnects.
    const bool overran = loop.work_done();  // missed deadlines are skipped, not run back to back
    if (!reopener.take_attempted()) link_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9, overran);
  }
}

}  // namespace cdpr::runtime
