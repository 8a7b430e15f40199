// The laser trace's centre line in an image, one point per image column, with sub-pixel
// accuracy: the centre-of-gravity (COG) baseline of the light-sectioning literature and a
// per-profile Gaussian fit (Gauss-Newton on peak, centre, width and background over the
// unsaturated pixels), each point with a confidence from its intensity, its width and the
// trace's image slope; the segment's ends and steep or doubtful points are then trimmed by that
// confidence. Pure and allocation-bounded; any thread.
#pragma once

#include <vector>

#include "cdpr/core/image.hpp"

namespace cdpr::scan {

enum class TraceMethod { cog, gauss };

struct TraceOptions {
  TraceMethod method = TraceMethod::gauss;
  double min_peak_dn = 25.0;      ///< a column's peak above its background needed for a point
  double cog_fraction = 0.3;      ///< COG: pixels above background + fraction x (peak - background)
  int window_px = 5;              ///< fit: half-window around the peak
  int saturation_dn = 250;        ///< fit: pixels at or above this are left out (clipped)
  double expected_sigma_px = 1.5; ///< line width the confidence expects (sigma along the column)
  double max_slope_deg = 60.0;    ///< confidence falls linearly to 0 at this image slope
  double min_confidence = 0.35;   ///< points below are trimmed
  double end_fraction = 0.1;      ///< the ends of each run: confidence tapers to 0 over this share
};

/// One centre point of the trace.
struct TracePoint {
  double x = 0;            ///< column (pixel centre), px
  double y = 0;            ///< sub-pixel row of the line's centre, px
  double peak_dn = 0;      ///< fitted or sampled peak above background
  double sigma_px = 0;     ///< fitted width (COG: second moment)
  double slope_deg = 0;    ///< image slope of the trace here
  double confidence = 0;   ///< 0..1; product of the intensity, width, slope and end terms
  bool kept = false;       ///< survived the trimming
};

/// The trace of one image: every column with a line, in column order.
struct Trace {
  std::vector<TracePoint> points;
  std::size_t kept() const;
};

/// Extracts the trace from an 8-bit grey image. An empty image gives an empty trace.
Trace extract_trace(const PlaneView& image, const TraceOptions& options = {});

}  // namespace cdpr::scan
