// The one clock of cdpr-servo: CLOCK_MONOTONIC, which frame timestamps (V4L2 buffers), deadlines
// and timeouts all use (std::chrono::steady_clock is the same clock on Linux). Any thread; no
// allocation.
#pragma once

#include <cstdint>

namespace cdpr {

/// CLOCK_MONOTONIC now, ns.
std::int64_t monotonic_now_ns();

/// CLOCK_MONOTONIC now, s.
double monotonic_now_s();

/// Sleeps until CLOCK_MONOTONIC reaches `t_ns` (an absolute deadline: no drift; a signal does not
/// cut the sleep short). Returns at once for a deadline in the past.
void sleep_until_ns(std::int64_t t_ns);

}  // namespace cdpr
