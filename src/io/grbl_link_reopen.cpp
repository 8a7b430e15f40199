// GrblLink after its port vanished: reopening the same device without resetting the board, so a
// board that only lost its USB link keeps its position (grbl_link.hpp: reopen()).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cdpr/io/grbl_link.hpp"

namespace cdpr::io {

using control::LinkFault;
using control::LinkState;

namespace {

// Settings that make the board's axis millimetres mean the same motor steps and motion:
// steps/mm, max rate, acceleration ($100.., $110.., $120.. of an axis).
constexpr int kSettingGroups[] = {100, 110, 120};

}  // namespace

Result<void> GrblLink::remember_settings() {
  auto all = read_settings();
  if (!all) return std::unexpected(all.error());
  settings_baseline_.clear();
  for (int group : kSettingGroups) {
    for (int axis : axis_index_) {
      if (auto it = all->find(group + axis); it != all->end()) settings_baseline_[it->first] = it->second;
    }
  }
  return {};
}

Result<void> GrblLink::check_settings_kept() {
  if (settings_baseline_.empty()) return {};
  auto now = read_settings();
  if (!now) return fail("$$ failed: " + now.error().message);
  for (const auto& [number, value] : settings_baseline_) {
    auto it = now->find(number);
    // `$$` prints 3 decimals: anything beyond that is a changed setting.
    if (it == now->end() || std::abs(it->second - value) > 5e-4 * std::max(1.0, std::abs(value))) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "settings changed: $%d was %.3f, now %s", number, value,
                    it == now->end() ? "missing" : std::to_string(it->second).c_str());
      return fail(buf);
    }
  }
  return {};
}

Result<GrblReopen> GrblLink::reopen() {
  if (port_.is_open()) return fail("grbl link: the port is still open");
  auto port = SerialPort::open(board_.port, board_.baud);
  if (!port) return std::unexpected(port.error());
  port_ = std::move(*port);
  // The loss is the fault until clear_fault(); the checks below need the link unfaulted.
  const LinkFault saved = snap_.fault == LinkFault::none ? LinkFault::disconnected : snap_.fault;
  const std::string saved_reason = snap_.fault_reason;
  snap_.fault = LinkFault::none;
  auto r = check_reopened();
  if (!r) port_.close();
  discard_all();
  if (port_.is_open() || snap_.fault != LinkFault::disconnected) {  // not lost again meanwhile
    snap_.fault = saved;
    snap_.fault_reason = saved_reason;
  }
  if (r) {
    ++snap_.reopens;
    snap_.board_was_reset = r->board_reset;
  }
  update_snapshot();
  if (!r) return fail(board_.port + ": " + r.error().message);
  return r;
}

Result<GrblReopen> GrblLink::check_reopened() {
  rx_len_ = 0;
  rx_overlong_ = false;
  last_rx_s_ = now_s();
  first_unanswered_poll_s_ = -1;
  stop_phase_ = StopPhase::none;
  expect_welcome_ = false;
  holding_ = false;
  need_preamble_ = true;
  const double timeout = board_.response_timeout_s;
  GrblReopen out;
  {
    // Bring-up rules while banners settle: any number is fine (and counted), no `?` meanwhile.
    // Nothing is reset: a board that kept running keeps its position.
    struct EndOfStartup {
      bool& flag;
      ~EndOfStartup() { flag = false; }
    } end_of_startup{in_startup_};
    in_startup_ = true;
    const std::uint64_t banners_before = banners_;
    settling_ = true;
    // A banner may be on its way: listen for the settle time from the reopening on.
    const double opened_s = now_s();
    auto quiet = wait_for([&] { return now_s() - std::max(last_banner_s_, opened_s) >= kBannerSettleS; },
                          kBannerSettleS + timeout);
    settling_ = false;
    if (!quiet) return fail("the board kept resetting: " + quiet.error().message);
    if (banners_ != banners_before) {
      out.board_reset = true;
      out.evidence = "its welcome banner came after reopening (" + info_.welcome + ")";
    }
    // `?` is answered in any state; `$` commands are refused while the board moves.
    if (auto st = query_status(); !st) return fail("no status report: " + st.error().message);
  }
  if (snap_.board_moving) {
    // Buffered lines still running: hold, then flush once held (the stop sequence's reset keeps
    // the position because the board is at rest by then).
    out.stopped_motion = true;
    begin_stop_sequence();
    auto held = wait_for([&] { return stop_phase_ == StopPhase::none && !expect_welcome_; }, 3 * timeout);
    if (!held) return fail("the board did not stop: " + held.error().message);
  }
  if (auto lines = command("$I", timeout); !lines) return fail("no answer to $I (" + lines.error().message + ")");
  if (auto s = check_settings_kept(); !s) return std::unexpected(s.error());
  if (auto st = query_status(); !st) return fail("no status report: " + st.error().message);
  bool at_zero = true;
  for (double v : snap_.reported_axis_mm) at_zero = at_zero && std::abs(v) < 1e-6;
  if (!out.board_reset && snap_.board_alarm && at_zero) {
    out.board_reset = true;
    out.evidence = "it is in alarm at position 0";
  }
  return out;
}

}  // namespace cdpr::io
