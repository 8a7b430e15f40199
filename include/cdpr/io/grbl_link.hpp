// GrblLink: the host side of the grbl 1.1 protocol on a serial port (grbl, grblHAL, FluidNC),
// implementing MotionLink for the control loop plus the blocking bring-up calls of `cdpr board`.
//
// Start-up: soft reset (0x18), wait for the welcome line, `$I` (version, [OPT:] RX buffer
// size), a status report (axis count), `$X` only if asked. Streaming: character counting -- the
// bytes of sent, unacknowledged lines (with their '\n') never exceed the board's RX buffer;
// every ok/error is matched to the oldest unacknowledged line. Real-time bytes (`?` `!` `~`
// 0x18 0x85) bypass the count. Faults latch with a one-line reason: silence beyond
// board.response_timeout_s, a vanished port, ALARM:N, error:N while streaming, an unasked reset,
// a lost acknowledgement. A rejected line or a lost acknowledgement stops motion (feed hold,
// then reset once stopped); an alarm has stopped it already.
// Threads: one owner thread. poll()/queue_move() do not allocate once running (fixed rings).
#pragma once

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdpr/control/control_options.hpp"
#include "cdpr/control/motion_link.hpp"
#include "cdpr/io/board_options.hpp"
#include "cdpr/io/grbl_line_ring.hpp"
#include "cdpr/io/grbl_protocol.hpp"
#include "cdpr/io/serial_port.hpp"

namespace cdpr::io {

/// What the board said about itself at start-up.
struct GrblBoardInfo {
  std::string welcome;     ///< the welcome line, e.g. "Grbl 1.1h ['$' for help]"
  std::string firmware;    ///< "Grbl" or "GrblHAL"
  std::string version;     ///< "1.1h"
  bool grblhal = false;
  std::vector<std::string> info_lines;  ///< everything `$I` printed (brackets removed)
  std::string ver;         ///< [VER:...] content
  std::string opt;         ///< [OPT:...] content
  std::optional<int> planner_blocks;     ///< from [OPT:]
  std::optional<int> reported_rx_bytes;  ///< from [OPT:]
  std::size_t rx_buffer_bytes = 0;       ///< what the link counts against (usable bytes)
  std::string rx_buffer_source;          ///< "config", "[OPT:]" or "classic default"
  int axes = 0;                          ///< coordinates in the status report
  bool started_in_alarm = false;
  /// It was still running buffered lines when start-up found it: held to rest before the reset.
  bool held_motion_on_startup = false;
  /// It reported ALARM:3 (reset while in motion) during start-up: its position may be lost.
  bool reset_in_motion_on_startup = false;
};

/// What GrblLink::reopen() found on the board.
struct GrblReopen {
  /// The board restarted while it was gone (its banner came unasked, or it is in alarm at
  /// position 0): its position is not the robot's.
  bool board_reset = false;
  std::string evidence;  ///< why board_reset ("welcome banner after reopening", ...), else ""
  bool stopped_motion = false;  ///< it was still moving (buffered lines) and was stopped
};

class GrblLink final : public control::MotionLink {
 public:
  /// Opens `board.port` at `board.baud` and brings the board up (see above). Fails with a one-line
  /// reason: port missing, no welcome within the response timeout, fewer axes than cables, ...
  static Result<std::unique_ptr<GrblLink>> connect(const BoardConfig& board, const ControlConfig& control);
  ~GrblLink() override;

  const GrblBoardInfo& info() const { return info_; }
  const GrblStatus& last_status() const { return status_; }

  // Blocking bring-up calls; nothing may be streaming (drained()).
  /// Sends one line and waits for its ok (returns the lines printed before it) or error:N (fails).
  Result<std::vector<std::string>> command(std::string_view line, double timeout_s = 0);
  /// `$$` as number -> value.
  Result<std::map<int, double>> read_settings();
  /// Sends `?` and waits for the next status report.
  Result<GrblStatus> query_status();
  /// poll()s until pred() holds; fails on a fault or after timeout_s.
  Result<void> wait_for(const std::function<bool()>& pred, double timeout_s);
  /// Jog cancel (0x85): stops a `$J=` jog and discards the queued jog moves.
  void jog_cancel();
  /// Reads `$$` and keeps the cable axes' steps/mm, max rate and acceleration, which reopen()
  /// checks a board that came back against.
  Result<void> remember_settings();
  /// After the port vanished: opens board.port again and checks the board without resetting it
  /// (banners may settle, `$I`, `$$` against remember_settings(), a status report); a board still
  /// running buffered lines is stopped (feed hold, then flushed once held: position kept). The
  /// latched fault stays until clear_fault(); snapshot().reopens / board_was_reset say what was
  /// found. Blocks for up to a few response timeouts. Fails with a one-line reason (port still
  /// missing, no answer, garbage, settings changed), the port closed again.
  Result<GrblReopen> reopen();

  // MotionLink
  void poll() override;
  Result<void> queue_move(const std::array<double, kCables>& axis_mm, double feed_mm_min) override;
  Result<void> queue_wait_idle() override;
  /// `G90 G1 <letter><angle> F<feed>` on the axis set_rotary_axis() named.
  Result<void> queue_rotary_move(double angle_deg, double feed_deg_min) override;
  /// Names the board axis that turns a scanned object (scan.rotary_axis, e.g. 'B'); its position
  /// is reported in the snapshot from then on. Fails for a letter grbl does not know or one a
  /// cable uses. Call before streaming.
  Result<void> set_rotary_axis(char letter);
  /// Queues a raw G-code line (without '\n'), counted and matched like any other.
  Result<void> queue_line(std::string_view line);
  std::size_t queue_space() const override;
  bool drained() const override;
  void feed_hold() override;
  void resume() override;
  void stop() override;
  void emergency_stop() override;
  /// Blocking: begin_clear_fault(), then poll() until it has ended (bring-up, `cdpr board`).
  Result<void> clear_fault() override;
  /// The clear as a state machine advanced by poll(), one step per call, never waiting: a reset
  /// the stop sequence still owes, the board's reset and its welcome (alarm, unasked reset,
  /// silence), a status report, `$X` if in alarm and a status after it; each wait ends at its
  /// board.response_timeout_s deadline. Same outcomes and reasons as the blocking form.
  void begin_clear_fault() override;
  /// While a clear runs, the fault it clears (state fault); otherwise the link's own state.
  const control::LinkSnapshot& snapshot() const override { return clear_hides_ ? shown_ : snap_; }
  /// A clear is running (begun, not ended).
  bool clearing() const { return clear_phase_ != ClearPhase::none; }


 private:
  GrblLink(SerialPort port, const BoardConfig& board, const ControlConfig& control);
  void handle_line(char* data, std::size_t len);
  void handle_ack(bool ok, int code);
  void handle_status(std::string_view line);
  void handle_welcome(std::string_view line);
  void handle_alarm(int code);
  void send_pending();
  Result<void> write_realtime(char byte);
  void latch_fault(control::LinkFault kind, std::string reason, bool stop_motion);
  void begin_stop_sequence();
  void discard_all();
  void lose_port(const std::string& why);
  void update_snapshot();
  Result<void> push_line(std::string_view line, bool wait_idle);
  Result<std::vector<std::string>> command_raw(std::string_view line, double timeout_s);
  void hold_if_moving();  ///< start-up, before its reset
  /// command() after the banners stopped (bring-up): a reset that flushed the line is retried.
  Result<std::vector<std::string>> settled_command(std::string_view line, double timeout_s);
  // A board still booting when the soft reset went out prints its boot banner first and the
  // reset's banner after it (real grblHAL within about a second of power-up); bring-up goes on
  // only once no banner has come for this long.
  static constexpr double kBannerSettleS = 0.3;
  Result<void> startup();
  Result<GrblReopen> check_reopened();
  Result<void> check_settings_kept();
  std::map<int, double> settings_baseline_;  ///< remember_settings()
  double now_s() const;
  // The clear (grbl_link_clear.cpp): each phase waits for one thing, checked like wait_for()
  // checks (what it waits for, then a fault, then the deadline).
  enum class ClearPhase { none, stop_reset, fault_reset, status, unlock, unlock_reject, status_after_unlock };
  void advance_clear();
  void start_clear_phase(ClearPhase phase);
  std::optional<Result<void>> clear_wait(bool done) const;
  void end_clear_phase(Result<void> r);
  void begin_fault_reset();
  void begin_status_check();
  void begin_unlock();
  void end_unlock(Result<void> r);
  void restore_fault_and_fail(std::string message);
  void finish_clear(Result<void> r);
  ClearPhase clear_phase_ = ClearPhase::none;
  double clear_deadline_s_ = 0;
  std::uint64_t clear_mark_ = 0;  ///< status reports (status phases) or banners (unlock) at the phase's start
  control::LinkFault clear_saved_fault_ = control::LinkFault::none;
  std::string clear_saved_reason_;
  int clear_reject_code_ = 0;
  control::LinkFault clear_shown_fault_ = control::LinkFault::none;  ///< the fault being cleared ...
  std::string clear_shown_reason_;                                    ///< ... and its reason
  bool clear_hides_ = false;  ///< snapshot() shows shown_: the link with the fault being cleared
  control::LinkSnapshot shown_;

  SerialPort port_;
  BoardConfig board_;
  ControlConfig control_;
  GrblBoardInfo info_;
  GrblStatus status_;
  control::LinkSnapshot snap_;
  GrblLineRing pending_;
  GrblLineRing in_flight_;
  std::array<int, kCables> axis_index_{0, 1, 2, 3};  ///< index of each cable axis in a status report
  int rotary_index_ = -1;   ///< the rotary axis in a status report (-1: none)
  char rotary_letter_ = 0;
  std::size_t max_pending_ = 16;
  std::size_t max_in_flight_lines_ = 0;
  std::uint64_t next_seq_ = 1;
  // Receive side.
  std::array<char, 512> rx_line_{};
  std::size_t rx_len_ = 0;
  bool rx_overlong_ = false;
  double last_rx_s_ = 0;
  double first_unanswered_poll_s_ = -1;
  double next_poll_s_ = 0;
  double last_status_s_ = -1;
  std::uint64_t status_count_at_stop_ = 0;
  // Protocol state.
  bool expect_welcome_ = false;   ///< we reset the board; its welcome line is due
  bool probing_ = false;          ///< start-up's look at the board before its reset
  bool in_startup_ = false;       ///< connect(): bring-up, where any number of banners is fine
  std::uint64_t banners_ = 0;     ///< welcome lines seen (a reset flushes whatever was pending)
  double last_banner_s_ = -1;     ///< when the latest one came
  bool settling_ = false;         ///< bring-up: waiting until no banner has come for a while
  bool need_preamble_ = true;     ///< G21 G90 before the next move (after start-up and each reset)
  bool holding_ = false;
  enum class StopPhase { none, hold_sent, reset_sent } stop_phase_ = StopPhase::none;
  bool stop_is_fault_ = false;
  std::vector<std::string>* collector_ = nullptr;  ///< bring-up calls collect printed lines here
  std::optional<std::pair<bool, int>> command_reply_;
  std::uint64_t command_seq_ = 0;
};

}  // namespace cdpr::io
