// The vision thread's step: the oldest frame from the capture -> vision ring, decoded when the
// source handed it over as JPEG (in tracking only the MCUs under the detector's windows; the
// whole frame when a landmark is lost or tracking is off), through the LandmarkDetector (ROI
// tracking, full-frame fallback), the effector measurement published to the vision -> control
// triple buffer, the landmarks and the frame's times to the telemetry queues, the buffer back
// to the pool. No lock, no allocation once warmed (the first frames size the decoder's rows).
// Threads: the vision thread (a test may call step() from its own).
#pragma once

#include <array>
#include <cstdint>

#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/runtime/image_tap.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::runtime {

class VisionStage {
 public:
  /// `decode_windows`: in tracking, decode JPEG frames only under the tracking windows
  /// (capture.decode_windows); false decodes every frame whole. `image_tap`: offered every
  /// measured frame (after its measurement is published) for the user's view; null for none.
  VisionStage(vision::LandmarkDetector& detector, Pipeline& pipeline, bool decode_windows = true,
              ImageTap* image_tap = nullptr)
      : detector_(detector), p_(pipeline), decode_windows_(decode_windows), image_tap_(image_tap) {}

  /// Measures one frame if the ring has one; false when it is empty.
  bool step();

 private:
  /// Decodes a JPEG frame (in part when tracking allows) and detects; nullptr for a corrupt
  /// frame (counted). Fills t.decoded_ns and t.partial.
  const vision::DetectionResult* decode_and_detect(io::FrameBuffer& buf, FrameTimes& t);

  vision::LandmarkDetector& detector_;
  Pipeline& p_;
  bool decode_windows_;
  io::MjpegDecoder decoder_;
  std::array<PixelRect, 32> windows_{};
  ImageTap* image_tap_;
  std::uint64_t generation_ = 0;
};

}  // namespace cdpr::runtime
