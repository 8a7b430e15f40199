// Internal: which square is which. Hypotheses pair two candidates with the first two fixed
// landmarks (a similarity from their world centres), predict the other fixed landmarks' image
// positions and sizes, and keep the hypothesis that explains the most landmarks; the effector
// is the remaining square whose size fits its configured size at that scale. Distractors that
// survive the square test still have to sit where the layout says.
#pragma once

#include <string>
#include <vector>

#include "cdpr/vision/vision_options.hpp"
#include "refine.hpp"

namespace cdpr::vision::detail {

struct Assignment {
  std::vector<int> fixed;  ///< candidate index per configured fixed landmark, -1 if not found
  int effector = -1;
};

/// Fills `out` (its vector is resized to the fixed landmark count; no allocation once sized).
void classify(const std::vector<SquareFit>& cands, const VisionConfig& cfg, Assignment& out);

}  // namespace cdpr::vision::detail
