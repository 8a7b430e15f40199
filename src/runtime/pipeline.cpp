#include "cdpr/runtime/pipeline.hpp"

#include <algorithm>

namespace cdpr::runtime {

Pipeline::Pipeline(std::unique_ptr<io::FramePool> frame_pool, double control_period_s)
    : pool(std::move(frame_pool)),
      frames(static_cast<std::size_t>(std::max(pool->size(), 3) - 2)),
      control_stats(control_period_s) {}

}  // namespace cdpr::runtime
