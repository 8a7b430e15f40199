#include "cdpr/runtime/latency.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::runtime {

double percentile(std::span<double> values, double p) {
  if (values.empty()) return 0;
  const double rank = std::ceil(std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(values.size()));
  const std::size_t k = std::clamp<std::size_t>(static_cast<std::size_t>(rank), 1, values.size()) - 1;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

void LatencyBreakdown::add_frame(const FrameTimes& t) {
  pending_[next_pending_] = t;
  next_pending_ = (next_pending_ + 1) % kPending;
}

void LatencyBreakdown::state_published(std::uint64_t generation, std::int64_t used_ns, std::int64_t published_ns) {
  FrameTimes* f = nullptr;
  for (FrameTimes& p : pending_) {
    if (p.generation == generation && generation != 0) f = &p;
  }
  if (f == nullptr || n_ == kMaxFrames) return;
  const auto ms = [c = f->capture_ns](std::int64_t t) { return static_cast<double>(t - c) * 1e-6; };
  const std::array<std::int64_t, kStages> at{f->handed_ns, f->decoded_ns, f->detected_ns, used_ns, published_ns};
  for (std::size_t s = 0; s < kStages; ++s) ms_[s][n_] = ms(at[s]);
  ms_[kStages][n_] = static_cast<double>(published_ns - f->handed_ns) * 1e-6;
  ++n_;
  if (f->ready_ns != 0) source_ms_[n_source_++] = ms(f->ready_ns);
  f->generation = 0;  // one state message per frame
}

namespace {
LatencyFigures figures(std::span<double> v) {
  LatencyFigures f;
  if (v.empty()) return f;
  f.max_ms = *std::max_element(v.begin(), v.end());
  f.p99_ms = percentile(v, 99);
  f.p50_ms = percentile(v, 50);
  return f;
}
}  // namespace

LatencyBreakdown::Period LatencyBreakdown::take() {
  Period p;
  p.frames = n_;
  for (std::size_t s = 0; s < kStages; ++s) p.stages[s] = figures(std::span(ms_[s].data(), n_));
  p.daemon = figures(std::span(ms_[kStages].data(), n_));
  p.source = figures(std::span(source_ms_.data(), n_source_));
  n_ = 0;
  n_source_ = 0;
  return p;
}

}  // namespace cdpr::runtime
