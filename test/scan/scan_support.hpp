// Shared helpers of the scan tests: the true trace per image column, and frames as views.
#pragma once

#include <cmath>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/sim/scan_render.hpp"

namespace cdpr::scan::test {

/// Per column, the true row of the trace when exactly one run crosses the column, else NaN;
/// `slope_deg` (optional) gets the true image slope there.
std::vector<double> column_truth(const sim::ScanFrame& f, std::vector<double>* slope_deg = nullptr);

inline PlaneView view_of(const sim::ScanFrame& f) { return {f.gray.data(), f.width, f.height, f.width}; }

/// Bias and RMS of measured minus true.
struct ErrorStats {
  double bias = 0, rms = 0, max_abs = 0;
  int n = 0;
};
ErrorStats stats(const std::vector<double>& errors);

}  // namespace cdpr::scan::test
