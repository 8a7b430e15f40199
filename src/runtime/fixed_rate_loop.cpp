#include "cdpr/runtime/fixed_rate_loop.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>

#include "cdpr/core/clock.hpp"
#include "cdpr/io/frame_source.hpp"

namespace cdpr::runtime {

double LoopStats::late_percentile_s(double pct) const {
  std::uint64_t total = 0;
  for (auto c : late_hist_us) total += c;
  if (total == 0) return 0;
  const double want = std::clamp(pct, 0.0, 100.0) / 100.0 * static_cast<double>(total);
  std::uint64_t acc = 0;
  for (int i = 0; i <= kBins; ++i) {
    acc += late_hist_us[static_cast<std::size_t>(i)];
    if (static_cast<double>(acc) >= want && acc > 0) return (i + 0.5) * 1e-6;
  }
  return kBins * 1e-6;
}

FixedRateLoop::FixedRateLoop(double rate_hz)
    : period_ns_(static_cast<std::int64_t>(std::llround(1e9 / std::max(rate_hz, 1e-3)))) {
  stats_.rate_hz = 1e9 / static_cast<double>(period_ns_);
}

std::uint64_t FixedRateLoop::wait_next() {
  if (next_ns_ < 0) {
    next_ns_ = io::monotonic_now_ns();
  } else {
    sleep_until_ns(next_ns_);
  }
  woke_ns_ = io::monotonic_now_ns();
  const std::int64_t late = std::max<std::int64_t>(0, woke_ns_ - next_ns_);
  const double late_s = static_cast<double>(late) * 1e-9;
  const auto bin = static_cast<std::size_t>(std::min<std::int64_t>(late / 1000, LoopStats::kBins));
  ++stats_.late_hist_us[bin];
  stats_.late_sum_s += late_s;
  stats_.max_late_s = std::max(stats_.max_late_s, late_s);
  ++stats_.ticks;
  stats_.mean_late_s = stats_.late_sum_s / static_cast<double>(stats_.ticks);
  next_ns_ += period_ns_;
  return stats_.ticks - 1;
}

bool FixedRateLoop::work_done() {
  const std::int64_t now = io::monotonic_now_ns();
  stats_.max_work_s = std::max(stats_.max_work_s, static_cast<double>(now - woke_ns_) * 1e-9);
  if (now <= next_ns_) return false;
  // Overrun: skip the deadlines already missed instead of running ticks back to back.
  ++stats_.overruns;
  const std::int64_t missed = (now - next_ns_) / period_ns_ + 1;
  stats_.skipped_ticks += static_cast<std::uint64_t>(missed);
  next_ns_ += missed * period_ns_;
  return true;
}

}  // namespace cdpr::runtime
