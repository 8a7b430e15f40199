// The latency breakdown of the daemon's frames: each frame's times along the frame path
// (FrameTimes, vision -> telemetry), and their percentiles over one health period, computed on
// the telemetry thread (LatencyBreakdown). Stages are counted from the frame's capture time
// (the source's timestamp), so per frame they never decrease, and neither do their percentiles.
// Threads: FrameTimes is plain data; LatencyBreakdown belongs to the telemetry thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace cdpr::runtime {

/// One frame's way through the daemon, CLOCK_MONOTONIC ns (0 = not known).
struct FrameTimes {
  std::uint64_t generation = 0;  ///< the measurement generation the frame became
  std::int64_t capture_ns = 0;   ///< the source's timestamp (exposure)
  std::int64_t ready_ns = 0;     ///< the source had it ready (the simulator: rendered, encoded)
  std::int64_t handed_ns = 0;    ///< the capture thread put it into the ring
  std::int64_t decoded_ns = 0;   ///< its planes ready on the vision thread
  std::int64_t detected_ns = 0;  ///< measured (before the measurement is published)
  bool partial = false;          ///< decoded only under the tracking windows
};

/// The `p`-th percentile (0 < p <= 100) of `values` by nearest rank: the smallest value with at
/// least p % of the values at or below it (p50 of 1..10 is 5, p99 is 10). Reorders `values`;
/// 0 for none.
double percentile(std::span<double> values, double p);

/// p50 / p99 / max of one stage, ms.
struct LatencyFigures {
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
};

/// Per health period: frames matched with the first state message that carried them.
class LatencyBreakdown {
 public:
  /// The stages reported, each from the capture time: handed over, decoded, detected, first
  /// control tick that used it, first state message published with it.
  static constexpr std::size_t kStages = 5;
  /// Frames kept per period (30 fps for one second is 30); beyond it the period's first ones stay.
  static constexpr std::size_t kMaxFrames = 512;

  /// A frame from the vision thread (kept until its state message is seen, or overwritten).
  void add_frame(const FrameTimes& t);
  /// The first state message that carried measurement `generation`, used by the control tick
  /// at `used_ns`, published at `published_ns`. Unknown generations are ignored.
  void state_published(std::uint64_t generation, std::int64_t used_ns, std::int64_t published_ns);

  struct Period {
    std::size_t frames = 0;
    std::array<LatencyFigures, kStages> stages{};
    LatencyFigures daemon;  ///< handed over -> state published: the daemon's own part
    LatencyFigures source;  ///< capture -> ready: the source's part (0 when it does not say)
  };
  /// The figures since the last take(), and a new period begins.
  Period take();

 private:
  static constexpr std::size_t kPending = 64;  // frames awaiting their state message
  std::array<FrameTimes, kPending> pending_{};
  std::size_t next_pending_ = 0;
  std::size_t n_ = 0, n_source_ = 0;
  std::array<std::array<double, kMaxFrames>, kStages + 1> ms_{};  // stages, then the daemon's part
  std::array<double, kMaxFrames> source_ms_{};
};

}  // namespace cdpr::runtime
