// The capture thread's step: one grab from the FrameSource into a pooled buffer, pushed to the
// capture -> vision ring (the oldest frame dropped and counted when vision is behind), the
// source's status published to the camera slot. No lock, no allocation.
// Threads: the capture thread (a test may call step() from its own).
#pragma once

#include <cstdint>

#include "cdpr/io/frame_source.hpp"
#include "cdpr/runtime/pipeline.hpp"

namespace cdpr::runtime {

class CaptureStage {
 public:
  enum class Step {
    frame,      ///< a frame went into the ring
    no_buffer,  ///< every buffer is in the ring or being measured: vision is behind
    timeout,
    error,      ///< corrupt frame or device error: counted; the source carries on
    end,        ///< the source has no more frames
  };
  /// `frame_timeout_s`: silence after which a source that does not watch itself is reported.
  CaptureStage(io::FrameSource& source, Pipeline& pipeline, double frame_timeout_s);

  Step step(double grab_timeout_s = 0.1);

 private:
  void publish(const io::SourceStatus& s);
  io::SourceStatus source_status() const;  // status() with the source's lost-frame count

  io::FrameSource& source_;
  Pipeline& p_;
  double frame_timeout_s_;
  std::int64_t last_frame_ns_;
  io::SourceStatus published_;
};

}  // namespace cdpr::runtime
