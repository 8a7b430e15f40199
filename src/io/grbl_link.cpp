#include "cdpr/io/grbl_link.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "cdpr/core/clock.hpp"

namespace cdpr::io {

using control::LinkFault;
using control::LinkState;

namespace {

constexpr char kReset = 0x18;
constexpr char kJogCancel = static_cast<char>(0x85);
constexpr double kWriteTimeoutS = 0.5;
constexpr double kBootloaderS = 2.5;
// How long start-up listens for a status before its reset (a running board answers `?` at once).
constexpr double kMotionProbeS = 0.25;
constexpr int kStartupAttempts = 3;
// Host queue and in-flight capacities (the config caps them further).
constexpr std::size_t kPendingCapacity = 1024;
constexpr std::size_t kInFlightCapacity = 512;

}  // namespace

double GrblLink::now_s() const {
  return monotonic_now_s();
}

GrblLink::GrblLink(SerialPort port, const BoardConfig& board, const ControlConfig& control)
    : port_(std::move(port)),
      board_(board),
      control_(control),
      pending_(kPendingCapacity),
      in_flight_(kInFlightCapacity) {
  max_pending_ = static_cast<std::size_t>(std::clamp(control.max_queued_lines, 1, static_cast<int>(kPendingCapacity)));
  max_in_flight_lines_ = control.max_lines_in_flight > 0
                             ? std::min<std::size_t>(static_cast<std::size_t>(control.max_lines_in_flight), kInFlightCapacity)
                             : kInFlightCapacity;
  for (int i = 0; i < kCables; ++i) {
    const int axis = grbl_axis_index(board.axis_letters[static_cast<std::size_t>(i)]);
    axis_index_[i] = axis >= 0 ? axis : i;
  }
  last_rx_s_ = now_s();
  next_poll_s_ = last_rx_s_;
}

GrblLink::~GrblLink() = default;

Result<std::unique_ptr<GrblLink>> GrblLink::connect(const BoardConfig& board, const ControlConfig& control) {
  auto port = SerialPort::open(board.port, board.baud);
  if (!port) return std::unexpected(port.error());
  std::unique_ptr<GrblLink> link(new GrblLink(std::move(*port), board, control));
  if (auto r = link->startup(); !r) return std::unexpected(r.error());
  return link;
}

Result<void> GrblLink::startup() {
  struct EndOfStartup {
    bool& flag;
    ~EndOfStartup() { flag = false; }
  } end_of_startup{in_startup_};
  port_.flush_input();
  snap_.state = LinkState::idle;
  in_startup_ = true;
  hold_if_moving();
  expect_welcome_ = true;
  if (auto w = write_realtime(kReset); !w) return w;
  const double timeout = board_.response_timeout_s;
  // Boards with an auto-reset on open (Arduino-style DTR) sit in their bootloader for up to ~2 s
  // and then print the welcome themselves; allow for that on top of the response timeout.
  const double welcome_timeout = timeout + kBootloaderS;
  auto welcomed = wait_for([&] { return !expect_welcome_; }, welcome_timeout);
  if (!welcomed) {
    char secs[32];
    std::snprintf(secs, sizeof secs, "%.1f", welcome_timeout);
    return fail(board_.port + ": no grbl welcome line within " + secs +
                " s after a soft reset (is it a grbl board? right baud rate?)");
  }
  // Until $I tells the RX size, count against the smallest buffer any grbl has.
  info_.rx_buffer_bytes = 127;
  auto lines = settled_command("$I", timeout);
  if (!lines) return fail(board_.port + ": $I failed: " + lines.error().message);
  for (const auto& l : *lines) {
    const GrblLine g = classify_line(l);
    if (g.kind != GrblLineKind::feedback && g.kind != GrblLineKind::message) continue;
    info_.info_lines.emplace_back(g.text);
    if (g.text.substr(0, 4) == "VER:") info_.ver = std::string(g.text.substr(4));
    if (auto o = parse_opt(g.text)) {
      info_.opt = std::string(g.text.substr(4));
      info_.planner_blocks = o->planner_blocks;
      info_.reported_rx_bytes = o->rx_buffer_bytes;
    }
  }
  if (board_.rx_buffer_bytes > 0) {
    info_.rx_buffer_bytes = static_cast<std::size_t>(board_.rx_buffer_bytes);
    info_.rx_buffer_source = "config";
  } else if (info_.reported_rx_bytes && *info_.reported_rx_bytes > 16) {
    // grbl reports its ring size; a ring of N bytes holds N - 1.
    info_.rx_buffer_bytes = static_cast<std::size_t>(*info_.reported_rx_bytes - 1);
    info_.rx_buffer_source = "[OPT:]";
  } else {
    info_.rx_buffer_bytes = 127;
    info_.rx_buffer_source = "classic default";
  }
  snap_.stats.rx_buffer_bytes = info_.rx_buffer_bytes;
  auto st = query_status();
  if (!st) return fail(board_.port + ": no status report: " + st.error().message);
  info_.axes = st->axes;
  int needed = 0;
  for (int i : axis_index_) needed = std::max(needed, i + 1);
  if (st->axes < needed) {
    return fail(board_.port + ": board reports " + std::to_string(st->axes) + " axes; cables on axes " +
                board_.axis_letters + " need " + std::to_string(needed) + " (classic grbl has 3)");
  }
  info_.started_in_alarm = st->state == GrblState::alarm;
  if (info_.started_in_alarm && board_.unlock_on_startup) {
    if (auto u = command("$X", timeout); !u) return fail(board_.port + ": $X failed: " + u.error().message);
    if (auto s2 = query_status(); !s2) return fail(board_.port + ": " + s2.error().message);
  }
  update_snapshot();
  return {};
}

// A board still running buffered lines (the daemon restarted moments after a crash) would take
// the start-up reset as a reset in motion (ALARM:3) and lose its position: it is held first, and
// the reset lands at rest. A board that does not answer at once (booting, in its bootloader) is
// not moving; the reset and its welcome are the real check.
void GrblLink::hold_if_moving() {
  struct EndOfProbe {
    bool& flag;
    ~EndOfProbe() { flag = false; }
  } end_of_probe{probing_};
  probing_ = true;
  expect_welcome_ = false;
  const std::uint64_t before = snap_.stats.status_reports;
  const double probe_s = std::min(kMotionProbeS, 0.5 * board_.response_timeout_s);
  const double start = now_s();
  next_poll_s_ = 0;
  (void)wait_for([&] { return snap_.stats.status_reports > before || now_s() - start > probe_s; }, probe_s + 0.1);
  first_unanswered_poll_s_ = -1;
  if (snap_.stats.status_reports == before || !snap_.board_moving) return;
  info_.held_motion_on_startup = true;
  begin_stop_sequence();
  // The stop sequence resets the board once the hold has completed; start-up's own reset follows.
  (void)wait_for([&] { return stop_phase_ != StopPhase::hold_sent; }, 3 * board_.response_timeout_s);
  stop_phase_ = StopPhase::none;
  first_unanswered_poll_s_ = -1;
}

Result<std::vector<std::string>> GrblLink::settled_command(std::string_view line, double timeout_s) {
  Result<std::vector<std::string>> r = fail("not sent");
  for (int attempt = 0; attempt < kStartupAttempts; ++attempt) {
    settling_ = true;
    auto quiet = wait_for([&] { return now_s() - last_banner_s_ >= kBannerSettleS; }, kBannerSettleS + timeout_s);
    settling_ = false;
    if (!quiet) return fail("the board kept resetting: " + quiet.error().message);
    const std::uint64_t banners_before = banners_;
    r = command(line, timeout_s);
    if (r || banners_ == banners_before) return r;  // answered, or failed for another reason
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// Receiving

void GrblLink::poll() {
  const double now = now_s();
  if (port_.is_open()) {
    std::array<char, 1024> buf;
    for (int reads = 0; reads < 8 && port_.is_open(); ++reads) {
      auto n = port_.read_some(buf, 0.0);
      if (!n) {
        lose_port(n.error().message);
        break;
      }
      if (*n == 0) break;
      last_rx_s_ = now;
      first_unanswered_poll_s_ = -1;
      for (std::size_t i = 0; i < *n; ++i) {
        const char c = buf[i];
        if (c == '\n' || c == '\r') {
          if (rx_overlong_) {
            ++snap_.stats.garbled_lines;
          } else if (rx_len_ > 0) {
            handle_line(rx_line_.data(), rx_len_);
          }
          rx_len_ = 0;
          rx_overlong_ = false;
        } else if (rx_len_ < rx_line_.size()) {
          rx_line_[rx_len_++] = c;
        } else {
          rx_overlong_ = true;
        }
      }
    }
  }
  if (port_.is_open()) {
    send_pending();
    const double period = 1.0 / board_.status_poll_rate_hz;
    // No `?` while waiting for the start-up welcome (a bootloader must not be fed bytes) or for
    // the banners to settle (a board still booting answers nothing).
    const bool booting = in_startup_ && (expect_welcome_ || settling_);
    if (now >= next_poll_s_ && !booting) {
      if (write_realtime('?')) {
        if (first_unanswered_poll_s_ < 0) first_unanswered_poll_s_ = now;
      }
      next_poll_s_ = std::max(next_poll_s_ + period, now + 0.5 * period);
    }
    if (first_unanswered_poll_s_ >= 0 && now - first_unanswered_poll_s_ > board_.response_timeout_s &&
        snap_.fault != LinkFault::no_response) {
      latch_fault(LinkFault::no_response,
                  "board stopped answering: nothing received for " +
                      std::to_string(static_cast<int>(std::lround((now - last_rx_s_) * 1000))) + " ms",
                  true);
    }
    // A line unacknowledged long after the board went idle will never be acknowledged.
    if (!in_flight_.empty() && last_status_s_ > 0 && status_.state == GrblState::idle &&
        last_status_s_ - in_flight_.front().sent_s > board_.response_timeout_s && stop_phase_ == StopPhase::none &&
        !expect_welcome_ && snap_.fault == LinkFault::none) {
      latch_fault(LinkFault::lost_ack,
                  "acknowledgement lost: line '" + std::string(in_flight_.front().view()) +
                      "' unanswered while the board is idle",
                  true);
    }
    // Stop sequence: once the hold has completed (Hold:0) or the board is idle, flush by reset.
    if (stop_phase_ == StopPhase::hold_sent && snap_.stats.status_reports > status_count_at_stop_ &&
        ((status_.state == GrblState::hold && status_.substate == 0) || status_.state == GrblState::idle ||
         status_.state == GrblState::alarm)) {
      stop_phase_ = StopPhase::reset_sent;
      expect_welcome_ = true;
      (void)write_realtime(kReset);
    }
  }
  if (clear_phase_ != ClearPhase::none) advance_clear();
  update_snapshot();
}

void GrblLink::handle_line(char* data, std::size_t len) {
  len = clean_line(data, len);
  const std::string_view line(data, len);
  const GrblLine g = classify_line(line);
  switch (g.kind) {
    case GrblLineKind::empty: ++snap_.stats.garbled_lines; break;
    case GrblLineKind::ok: handle_ack(true, 0); break;
    case GrblLineKind::error: handle_ack(false, g.code); break;
    case GrblLineKind::alarm: handle_alarm(g.code); break;
    case GrblLineKind::status: handle_status(line); break;
    case GrblLineKind::welcome: handle_welcome(line); break;
    case GrblLineKind::message:
      ++snap_.stats.messages;
      if (collector_) collector_->emplace_back(line);
      break;
    case GrblLineKind::feedback:
    case GrblLineKind::setting:
      if (collector_) collector_->emplace_back(line);
      break;
    case GrblLineKind::other: ++snap_.stats.garbled_lines; break;
  }
}

void GrblLink::handle_ack(bool ok, int code) {
  if (in_flight_.empty()) {
    ++snap_.stats.unmatched_acks;
    return;
  }
  GrblLineSlot& slot = in_flight_.front();
  snap_.stats.bytes_in_flight -= slot.len;
  const std::uint64_t seq = slot.seq;
  if (ok) {
    ++snap_.stats.acks_ok;
  } else {
    ++snap_.stats.acks_error;
  }
  if (seq == command_seq_) {
    command_reply_ = std::make_pair(ok, code);
  } else if (!ok && snap_.fault == LinkFault::none && stop_phase_ == StopPhase::none) {
    latch_fault(LinkFault::rejected_line,
                "board rejected line '" + std::string(slot.view()) + "': error:" + std::to_string(code) + " (" +
                    grbl_error_text(code) + ")",
                true);
  }
  in_flight_.pop_front();
}

void GrblLink::handle_status(std::string_view line) {
  auto st = parse_status(line);
  if (!st) {
    ++snap_.stats.bad_status_reports;
    return;
  }
  ++snap_.stats.status_reports;
  if (st->has_wco) {
    status_.wco_mm = st->wco_mm;
    status_.has_wco = true;
  }
  const auto wco = status_.wco_mm;
  const bool had_wco = status_.has_wco;
  status_ = *st;
  status_.wco_mm = wco;
  status_.has_wco = had_wco;
  if (status_.has_wpos && !status_.has_mpos) {
    // MPos = WPos + WCO (the last WCO the board sent; zero until it sends one).
    for (int i = 0; i < kGrblMaxAxes; ++i) status_.mpos_mm[i] = status_.wpos_mm[i] + status_.wco_mm[i];
    status_.has_mpos = true;
  }
  last_status_s_ = now_s();
  if (status_.has_mpos) {
    bool enough = true;
    for (int i = 0; i < kCables; ++i) enough = enough && axis_index_[i] < status_.axes;
    if (enough) {
      for (int i = 0; i < kCables; ++i) snap_.reported_axis_mm[i] = status_.mpos_mm[axis_index_[i]];
      snap_.position_valid = true;
    }
    if (rotary_index_ >= 0 && rotary_index_ < status_.axes) {
      snap_.reported_rotary_deg = status_.mpos_mm[rotary_index_];
      snap_.rotary_valid = true;
    }
  }
  snap_.board_alarm = status_.state == GrblState::alarm;
  snap_.board_moving = status_.state == GrblState::run || status_.state == GrblState::jog ||
                       status_.state == GrblState::home ||
                       (status_.state == GrblState::hold && status_.substate != 0);
}

void GrblLink::handle_welcome(std::string_view line) {
  if (auto w = parse_welcome(line)) {
    info_.welcome = std::string(line);
    info_.firmware = w->firmware;
    info_.version = w->version;
    info_.grblhal = w->grblhal;
  }
  // A reset flushes the board's RX buffer and planner: whatever was in flight is gone.
  discard_all();
  need_preamble_ = true;
  holding_ = false;
  ++banners_;
  last_banner_s_ = now_s();
  if (in_startup_) {  // the boot banner, our reset's banner, or both: expected during bring-up
    expect_welcome_ = false;
    return;
  }
  if (expect_welcome_) {
    expect_welcome_ = false;
    if (stop_phase_ == StopPhase::reset_sent) stop_phase_ = StopPhase::none;
    return;
  }
  if (snap_.fault == LinkFault::none) {
    latch_fault(LinkFault::board_reset, "board reset on its own (" + std::string(line) + ")", false);
  }
}

void GrblLink::handle_alarm(int code) {
  ++snap_.stats.alarms;
  snap_.board_alarm = true;
  // An alarm has stopped motion and (on grbl) reset the board's buffers: nothing more will be acked.
  pending_.clear();
  // Lines from before this start-up (an alarm the board has shown since) are the reset's to clear.
  if (probing_) return;
  if (in_startup_ && code == 3) info_.reset_in_motion_on_startup = true;
  if (expect_welcome_) {
    // We reset the board: an alarm now is ALARM:3 from that reset (emergency stop, start-up while
    // it ran) or a stale one from before; the status tells the alarm state. Only at the end of a
    // stop sequence does ALARM:3 matter: the board was not at rest, its position may be lost.
    if (code != 3 || stop_phase_ != StopPhase::reset_sent || snap_.fault != LinkFault::none) return;
  } else {
    discard_all();
  }
  if (snap_.fault == LinkFault::none || snap_.fault == LinkFault::rejected_line ||
      snap_.fault == LinkFault::lost_ack) {
    latch_fault(LinkFault::alarm, "ALARM:" + std::to_string(code) + " (" + grbl_alarm_text(code) + ")", false);
  }
}

// ---------------------------------------------------------------------------------------------
// Sending

Result<void> GrblLink::write_realtime(char byte) {
  if (!port_.is_open()) return fail("port is closed");
  auto r = port_.write_all(std::span<const char>(&byte, 1), kWriteTimeoutS);
  if (!r) lose_port(r.error().message);
  return r;
}

void GrblLink::send_pending() {
  if (snap_.fault != LinkFault::none && command_seq_ == 0) return;
  if (stop_phase_ != StopPhase::none || expect_welcome_) return;
  while (!pending_.empty() && !in_flight_.full() && in_flight_.size() < max_in_flight_lines_) {
    GrblLineSlot& p = pending_.front();
    if (snap_.stats.bytes_in_flight + p.len > info_.rx_buffer_bytes) break;
    auto w = port_.write_all(std::span<const char>(p.text, p.len), kWriteTimeoutS);
    if (!w) {
      lose_port(w.error().message);
      return;
    }
    GrblLineSlot& f = in_flight_.next_slot();
    std::memcpy(f.text, p.text, p.len);
    f.len = p.len;
    f.wait_idle = p.wait_idle;
    f.seq = p.seq;
    f.sent_s = now_s();
    in_flight_.push_back();
    pending_.pop_front();
    snap_.stats.bytes_in_flight += f.len;
    snap_.stats.peak_bytes_in_flight = std::max(snap_.stats.peak_bytes_in_flight, snap_.stats.bytes_in_flight);
    ++snap_.stats.lines_sent;
  }
}

Result<void> GrblLink::push_line(std::string_view line, bool wait_idle) {
  if (pending_.full() || pending_.size() >= max_pending_ + 1) return fail("grbl link: host queue is full");
  if (line.size() + 1 > kGrblMaxLineBytes || line.size() + 1 > std::max<std::size_t>(info_.rx_buffer_bytes, 1)) {
    return fail("grbl link: line too long for the board (" + std::to_string(line.size() + 1) + " bytes)");
  }
  for (char c : line) {
    if (c == '\n' || c == '\r' || c == '?' || c == '!' || c == '~' || static_cast<unsigned char>(c) >= 0x80 ||
        static_cast<unsigned char>(c) < 0x20) {
      return fail("grbl link: line contains a control or real-time character");
    }
  }
  GrblLineSlot& s = pending_.next_slot();
  std::memcpy(s.text, line.data(), line.size());
  s.text[line.size()] = '\n';
  s.len = static_cast<std::uint16_t>(line.size() + 1);
  s.wait_idle = wait_idle;
  s.seq = next_seq_++;
  pending_.push_back();
  ++snap_.stats.lines_queued;
  return {};
}

Result<void> GrblLink::queue_line(std::string_view line) {
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  if (!port_.is_open()) return fail("grbl link: port is closed");
  if (stop_phase_ != StopPhase::none) return fail("grbl link: stopping");
  return push_line(line, false);
}

Result<void> GrblLink::queue_move(const std::array<double, kCables>& axis_mm, double feed_mm_min) {
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  if (!port_.is_open()) return fail("grbl link: port is closed");
  if (stop_phase_ != StopPhase::none) return fail("grbl link: stopping");
  if (queue_space() == 0) return fail("grbl link: host queue is full");
  if (need_preamble_) {
    if (auto r = push_line("G21G90", false); !r) return r;
    need_preamble_ = false;
  }
  char line[kGrblMaxLineBytes];
  const std::size_t n = format_g1(line, sizeof line, board_.axis_letters, axis_mm, feed_mm_min);
  if (n == 0) return fail("grbl link: move target or feed is not a finite positive number");
  if (auto r = push_line(std::string_view(line, n - 1), false); !r) return r;
  snap_.commanded_axis_mm = axis_mm;
  update_snapshot();
  return {};
}

Result<void> GrblLink::set_rotary_axis(char letter) {
  const int axis = grbl_axis_index(letter);
  if (axis < 0) return fail(std::string("rotary axis '") + letter + "' is no grbl axis (" + std::string(kGrblAxisLetters) + ")");
  if (board_.axis_letters.find(letter) != std::string::npos) {
    return fail(std::string("rotary axis ") + letter + " drives a cable (board.axis_letters " + board_.axis_letters + ")");
  }
  if (info_.axes > 0 && axis >= info_.axes) {
    return fail(board_.port + ": board reports " + std::to_string(info_.axes) + " axes; the rotary axis " + letter +
                " needs " + std::to_string(axis + 1));
  }
  rotary_index_ = axis;
  rotary_letter_ = letter;
  return {};
}

Result<void> GrblLink::queue_rotary_move(double angle_deg, double feed_deg_min) {
  if (rotary_index_ < 0) return fail("grbl link: no rotary axis configured");
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  if (!port_.is_open()) return fail("grbl link: port is closed");
  if (stop_phase_ != StopPhase::none) return fail("grbl link: stopping");
  if (queue_space() == 0) return fail("grbl link: host queue is full");
  if (!std::isfinite(angle_deg) || !std::isfinite(feed_deg_min) || feed_deg_min <= 0) {
    return fail("grbl link: rotary target or feed is not a finite positive number");
  }
  if (need_preamble_) {
    if (auto r = push_line("G21G90", false); !r) return r;
    need_preamble_ = false;
  }
  char line[kGrblMaxLineBytes];
  const int n = std::snprintf(line, sizeof line, "G90G1%c%.4fF%.3f", rotary_letter_, angle_deg, feed_deg_min);
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof line) return fail("grbl link: rotary move line too long");
  if (auto r = push_line(std::string_view(line, static_cast<std::size_t>(n)), false); !r) return r;
  update_snapshot();
  return {};
}

Result<void> GrblLink::queue_wait_idle() {
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  if (!port_.is_open()) return fail("grbl link: port is closed");
  if (stop_phase_ != StopPhase::none) return fail("grbl link: stopping");
  return push_line("G4P0", true);
}

std::size_t GrblLink::queue_space() const {
  if (snap_.fault != LinkFault::none || stop_phase_ != StopPhase::none || !port_.is_open()) return 0;
  const std::size_t used = pending_.size();
  // One slot is kept for the preamble that follows a reset.
  return used >= max_pending_ ? 0 : max_pending_ - used;
}

bool GrblLink::drained() const { return pending_.empty() && in_flight_.empty(); }

void GrblLink::feed_hold() {
  holding_ = true;
  (void)write_realtime('!');
  update_snapshot();
}

void GrblLink::resume() {
  holding_ = false;
  (void)write_realtime('~');
  update_snapshot();
}

void GrblLink::jog_cancel() { (void)write_realtime(kJogCancel); }

void GrblLink::begin_stop_sequence() {
  pending_.clear();
  if (!port_.is_open()) return;
  stop_phase_ = StopPhase::hold_sent;
  status_count_at_stop_ = snap_.stats.status_reports;
  (void)write_realtime('!');
  next_poll_s_ = 0;  // ask for a status right away
}

void GrblLink::stop() {
  if (stop_phase_ != StopPhase::none || !port_.is_open()) return;
  begin_stop_sequence();
  update_snapshot();
}

void GrblLink::emergency_stop() {
  pending_.clear();
  if (port_.is_open()) {
    expect_welcome_ = true;
    stop_phase_ = StopPhase::none;
    (void)write_realtime(kReset);
  }
  latch_fault(LinkFault::emergency_stop, "emergency stop: board reset, motion stopped", false);
}

void GrblLink::discard_all() {
  snap_.stats.discarded_lines += pending_.size() + in_flight_.size();
  pending_.clear();
  in_flight_.clear();
  snap_.stats.bytes_in_flight = 0;
}

void GrblLink::lose_port(const std::string& why) {
  port_.close();
  discard_all();
  stop_phase_ = StopPhase::none;
  expect_welcome_ = false;
  if (snap_.fault != LinkFault::disconnected) {
    snap_.fault = LinkFault::none;  // a vanished port overrides any earlier fault
    latch_fault(LinkFault::disconnected, why + "; the board may still run what it had buffered", false);
  }
}

void GrblLink::latch_fault(LinkFault kind, std::string reason, bool stop_motion) {
  if (snap_.fault != LinkFault::none && kind != LinkFault::alarm && kind != LinkFault::emergency_stop) return;
  snap_.fault = kind;
  snap_.fault_reason = std::move(reason);
  pending_.clear();
  if (stop_motion && port_.is_open()) {
    if (kind == LinkFault::no_response) {
      // Best effort: a silent board may still hear us.
      (void)write_realtime('!');
      (void)write_realtime(kReset);
      expect_welcome_ = true;
      discard_all();
    } else if (stop_phase_ == StopPhase::none) {
      begin_stop_sequence();
    }
  }
  update_snapshot();
}

// ---------------------------------------------------------------------------------------------
// Blocking bring-up calls

Result<void> GrblLink::wait_for(const std::function<bool()>& pred, double timeout_s) {
  const double deadline = now_s() + timeout_s;
  while (true) {
    poll();
    if (pred()) return {};
    if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
    if (now_s() > deadline) return fail("timed out after " + std::to_string(timeout_s) + " s");
    // poll() itself never waits; 1 ms keeps bring-up replies prompt without spinning.
    timespec ts{0, 1'000'000};
    nanosleep(&ts, nullptr);
  }
}

Result<std::vector<std::string>> GrblLink::command_raw(std::string_view line, double timeout_s) {
  if (!drained()) return fail("grbl link: busy streaming; command '" + std::string(line) + "' refused");
  std::vector<std::string> lines;
  collector_ = &lines;
  command_reply_.reset();
  auto pushed = push_line(line, false);
  if (!pushed) {
    collector_ = nullptr;
    return std::unexpected(pushed.error());
  }
  command_seq_ = next_seq_ - 1;
  const std::uint64_t banners_before = banners_;
  // A reset while the line is pending flushed it: its answer will never come.
  auto r = wait_for([&] { return command_reply_.has_value() || banners_ != banners_before; },
                    timeout_s > 0 ? timeout_s : board_.response_timeout_s);
  collector_ = nullptr;
  command_seq_ = 0;
  if (r && !command_reply_) r = fail("the board reset while it was pending");
  if (!r) {
    discard_all();
    return fail("'" + std::string(line) + "': " + r.error().message);
  }
  if (!command_reply_->first) {
    const int code = command_reply_->second;
    // grblHAL keeps rejecting G-code after an error until an empty line clears it.
    if (auto p = push_line("", false); p) {
      command_seq_ = next_seq_ - 1;
      command_reply_.reset();
      (void)wait_for([&] { return command_reply_.has_value(); }, board_.response_timeout_s);
      command_seq_ = 0;
    }
    return fail("'" + std::string(line) + "' rejected: error:" + std::to_string(code) + " (" +
                grbl_error_text(code) + ")");
  }
  return lines;
}

Result<std::vector<std::string>> GrblLink::command(std::string_view line, double timeout_s) {
  if (snap_.fault != LinkFault::none) return fail("grbl link fault: " + snap_.fault_reason);
  return command_raw(line, timeout_s);
}

Result<std::map<int, double>> GrblLink::read_settings() {
  auto lines = command("$$");
  if (!lines) return std::unexpected(lines.error());
  std::map<int, double> out;
  for (const auto& l : *lines) {
    const GrblLine g = classify_line(l);
    if (g.kind == GrblLineKind::setting) out[g.code] = g.value;
  }
  if (out.empty()) return fail("$$ printed no settings");
  return out;
}

Result<GrblStatus> GrblLink::query_status() {
  const std::uint64_t before = snap_.stats.status_reports;
  next_poll_s_ = 0;
  auto r = wait_for([&] { return snap_.stats.status_reports > before; }, board_.response_timeout_s);
  if (!r) return fail("status report: " + r.error().message);
  return status_;
}

void GrblLink::update_snapshot() {
  snap_.port_open = port_.is_open();
  snap_.lines_pending = pending_.size();
  snap_.lines_in_flight = in_flight_.size();
  // A silent board never completes its reset: that is the no_response fault, not a stop to wait for.
  snap_.stop_in_progress = port_.is_open() && (stop_phase_ != StopPhase::none ||
                                               (expect_welcome_ && snap_.fault != LinkFault::no_response));
  snap_.reported_age_s = last_status_s_ > 0 ? now_s() - last_status_s_ : 0.0;
  if (snap_.fault != LinkFault::none) {
    snap_.state = LinkState::fault;
  } else if (!port_.is_open()) {
    snap_.state = LinkState::disconnected;
  } else if (stop_phase_ != StopPhase::none) {
    snap_.state = LinkState::stopping;
  } else if (holding_) {
    snap_.state = LinkState::holding;
  } else if (!pending_.empty() || !in_flight_.empty() || snap_.board_moving) {
    snap_.state = LinkState::running;
  } else {
    snap_.state = LinkState::idle;
  }
  // Until a clear has ended its outcome is unknown: the fault it clears is what is shown (the
  // phases run with the fault lifted, as the blocking clear always did).
  clear_hides_ = clear_phase_ != ClearPhase::none && clear_shown_fault_ != LinkFault::none;
  if (clear_hides_) {
    shown_ = snap_;  // strings assign into reused capacity
    shown_.fault = clear_shown_fault_;
    shown_.fault_reason = clear_shown_reason_;
    shown_.state = LinkState::fault;
  }
}

}  // namespace cdpr::io
