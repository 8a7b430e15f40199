// The vision thread's step: the oldest frame from the capture -> vision ring through the
// LandmarkDetector (ROI tracking, full-frame fallback), the effector measurement published to
// the vision -> control triple buffer, the landmarks to the telemetry queue, the buffer back to
// the pool. No lock, no allocation.
// Threads: the vision thread (a test may call step() from its own).
#pragma once

#include <cstdint>

#include "cdpr/runtime/image_tap.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::runtime {

class VisionStage {
 public:
  /// `image_tap`: offered every measured frame (after its measurement is published) for the
  /// user's view; null for none.
  VisionStage(vision::LandmarkDetector& detector, Pipeline& pipeline, ImageTap* image_tap = nullptr)
      : detector_(detector), p_(pipeline), image_tap_(image_tap) {}

  /// Measures one frame if the ring has one; false when it is empty.
  bool step();

 private:
  vision::LandmarkDetector& detector_;
  Pipeline& p_;
  ImageTap* image_tap_;
  std::uint64_t generation_ = 0;
};

}  // namespace cdpr::runtime
