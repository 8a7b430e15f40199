// Mode selection as uvcvideo does it (internal to fake_uvc). Pure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "fake_uvc.hpp"

namespace cdpr::test::fake_uvc {

/// Index of the mode S_FMT picks for the request (an unknown format falls back to the first).
std::size_t nearest_mode(const std::vector<Mode>& modes, std::uint32_t fourcc, int width_px, int height_px);
/// The mode's interval nearest to `wanted` (zero = the default, the first).
Interval nearest_interval(const Mode& mode, Interval wanted);
std::int64_t interval_ns(Interval i);

}  // namespace cdpr::test::fake_uvc
