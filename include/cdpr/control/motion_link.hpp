// MotionLink: the small hardware seam between the control loop and a motion board. The control
// loop queues absolute four-axis targets (mm on the board's step grid, one per cable, X Y Z A)
// with a feed rate; the link streams them without overfilling the board, polls its position and
// turns every problem into a latched fault with a one-line reason.
// Implementations: io/grbl_link.hpp (a grbl 1.1 board on a serial port) and test doubles.
// Threads: all methods from one thread (the thread that owns the link: control or link thread);
// no method blocks except clear_fault() (its non-blocking form is begin_clear_fault()), and
// poll()/queue_move() never allocate once running.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/cable_count.hpp"

namespace cdpr::control {

enum class LinkState {
  disconnected,  ///< no board (port closed or gone)
  idle,          ///< board idle, nothing queued
  running,       ///< lines queued or in flight, or the board moving
  holding,       ///< feed hold (by feed_hold(); resume() continues)
  stopping,      ///< stop(): feed hold, then the board's buffers are flushed (soft reset)
  fault          ///< latched; nothing is sent until clear_fault()
};

enum class LinkFault {
  none,
  no_response,     ///< the board stopped answering (response timeout)
  disconnected,    ///< the port vanished (unplugged, pty closed)
  alarm,           ///< the board raised ALARM:N
  rejected_line,   ///< the board answered error:N to a streamed line
  lost_ack,        ///< a line was never acknowledged although the board is idle
  board_reset,     ///< the board restarted on its own (welcome line unasked)
  emergency_stop,  ///< emergency_stop() was called
  protocol         ///< anything else the link cannot continue from (queue overflow, ...)
};
const char* to_string(LinkState s);
const char* to_string(LinkFault f);

struct LinkStats {
  std::uint64_t lines_queued = 0;
  std::uint64_t lines_sent = 0;
  std::uint64_t acks_ok = 0;
  std::uint64_t acks_error = 0;
  std::uint64_t unmatched_acks = 0;   ///< ok/error with no line waiting for it (should stay 0)
  std::uint64_t discarded_lines = 0;  ///< lines flushed by a reset or alarm, never acknowledged
  std::uint64_t garbled_lines = 0;    ///< received lines that meant nothing (noise)
  std::uint64_t status_reports = 0;
  std::uint64_t bad_status_reports = 0;
  std::uint64_t alarms = 0;
  std::uint64_t messages = 0;
  std::size_t bytes_in_flight = 0;       ///< sent, not yet acknowledged (character counting)
  std::size_t peak_bytes_in_flight = 0;  ///< never above rx_buffer_bytes
  std::size_t rx_buffer_bytes = 0;       ///< the board RX buffer the link counts against
};

struct LinkSnapshot {
  LinkState state = LinkState::disconnected;
  LinkFault fault = LinkFault::none;
  std::string fault_reason;  ///< one line; empty without a fault (assigned only when a fault latches)
  bool board_alarm = false;  ///< the board is in its alarm state (needs unlock)
  bool board_moving = false; ///< last status: Run/Jog/Hold in progress
  /// A stop (feed hold, then flush) or a reset is still completing; keep calling poll().
  bool stop_in_progress = false;
  /// Last reported machine position of the four cable axes, mm; valid once a status arrived.
  bool position_valid = false;
  std::array<double, kCables> reported_axis_mm{};
  double reported_age_s = 0;  ///< how old the last status report is
  /// Target of the last move queued (what the board is heading to), mm.
  std::array<double, kCables> commanded_axis_mm{};
  /// The port is open (false once it vanished, until it was reopened).
  bool port_open = false;
  /// Times the port was reopened after it vanished, and whether the board had reset meanwhile
  /// (its banner came unasked, or it was in alarm at position 0) the latest time: then its
  /// position is not the robot's and the robot needs homing.
  std::uint32_t reopens = 0;
  bool board_was_reset = false;
  /// The rotary axis (a scan's turntable, set_rotary_axis()): last reported angle, deg; valid
  /// once a status report carried it.
  bool rotary_valid = false;
  double reported_rotary_deg = 0;
  std::size_t lines_pending = 0;    ///< queued on the host, not yet sent
  std::size_t lines_in_flight = 0;  ///< sent, not yet acknowledged
  LinkStats stats;
};

class MotionLink {
 public:
  virtual ~MotionLink() = default;
  /// Services the link without blocking: reads replies, sends queued lines as the board's
  /// buffer allows, polls the status, checks timeouts. Call it at a steady rate (>= 100 Hz).
  virtual void poll() = 0;
  /// Queues an absolute move of the four axes (G90 G1). Fails when faulted, stopping or full.
  virtual Result<void> queue_move(const std::array<double, kCables>& axis_mm, double feed_mm_min) = 0;
  /// Queues an absolute move of the rotary axis alone (the object's turntable of a profile scan:
  /// scan.rotary_axis), deg, at `feed_deg_min`. Fails when the link has no rotary axis (the
  /// default), is faulted, stopping or full.
  virtual Result<void> queue_rotary_move(double angle_deg, double feed_deg_min) {
    (void)angle_deg;
    (void)feed_deg_min;
    return fail("this motion link has no rotary axis");
  }
  /// Queues a marker acknowledged only once all motion before it has ended (grbl: G4 P0).
  virtual Result<void> queue_wait_idle() = 0;
  /// How many more lines queue_move() takes now.
  virtual std::size_t queue_space() const = 0;
  /// Nothing queued and nothing in flight.
  virtual bool drained() const = 0;
  virtual void feed_hold() = 0;
  virtual void resume() = 0;
  /// Feed hold, then flush everything queued in the host and the board once motion has stopped.
  /// Asynchronous: completes in poll() (state stopping -> idle).
  virtual void stop() = 0;
  /// Immediate reset of the board (motion stops at once, position may be lost) and a latched
  /// emergency_stop fault.
  virtual void emergency_stop() = 0;
  /// Explicitly clears a latched fault (unlocking the board if it is in alarm). May block for
  /// up to the response timeout. Fails if the board cannot be brought back (e.g. port gone).
  virtual Result<void> clear_fault() = 0;
  /// clear_fault() without blocking, for loops with a deadline of their own: starts the clear,
  /// which poll() advances (the board's reset, its welcome, the unlock), and whose outcome
  /// take_clear_outcome() hands over once it has ended; the snapshot keeps showing the fault
  /// until then. The default runs clear_fault() at once (links whose clear does not wait).
  virtual void begin_clear_fault() { clear_outcome_ = clear_fault(); }
  /// The outcome of the clear begun by begin_clear_fault() once it has ended, and only once;
  /// nullopt while it runs or when none was begun.
  virtual std::optional<Result<void>> take_clear_outcome() { return std::exchange(clear_outcome_, std::nullopt); }
  virtual const LinkSnapshot& snapshot() const = 0;

 protected:
  std::optional<Result<void>> clear_outcome_;  ///< the ended clear, until taken
};

inline const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::disconnected: return "disconnected";
    case LinkState::idle: return "idle";
    case LinkState::running: return "running";
    case LinkState::holding: return "holding";
    case LinkState::stopping: return "stopping";
    case LinkState::fault: return "fault";
  }
  return "?";
}

inline const char* to_string(LinkFault f) {
  switch (f) {
    case LinkFault::none: return "none";
    case LinkFault::no_response: return "no_response";
    case LinkFault::disconnected: return "disconnected";
    case LinkFault::alarm: return "alarm";
    case LinkFault::rejected_line: return "rejected_line";
    case LinkFault::lost_ack: return "lost_ack";
    case LinkFault::board_reset: return "board_reset";
    case LinkFault::emergency_stop: return "emergency_stop";
    case LinkFault::protocol: return "protocol";
  }
  return "?";
}

}  // namespace cdpr::control
