// The simulated webcam as a FrameSource (capture.source sim): frames of the robot at its TRUE
// pose (sim/sim_camera.hpp), paced at sim.camera.rate_hz on absolute CLOCK_MONOTONIC deadlines
// (no drift), each exposed at its deadline: the pose callback is sampled then, capture_ns is
// that instant, and the frame is rendered and JPEG-encoded like a webcam's MJPEG frame, then
// held back until exposure + latency_s (latency compensation tests). `sequence` counts the
// frames delivered from 0; due frames that were never delivered are frames_lost(). No heap
// allocation per frame once warmed.
//
// Two ways to run (SimCameraSourceOptions): inline, grab() renders on the caller's thread (tests,
// tools); or on its own render thread (the daemon), which renders each frame at its deadline
// while the capture thread hands the previous one on, so a 30 fps camera keeps its rate when
// render and encode take a large part of a frame period. The frame is delivered either decoded
// into the buffer's planes by io::MjpegDecoder, or as its JPEG bytes (FrameBuffer::jpeg) for the
// vision stage to decode (in part, while tracking).
// Threads: grab() from one thread (the capture thread); the pose callback runs on the render
// thread when there is one, else on the caller's (it must be safe to call from there).
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "cdpr/config/config.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/runtime/spsc_queue.hpp"
#include "cdpr/sim/sim_camera.hpp"

namespace cdpr::runtime {

struct SimCameraSourceOptions {
  double rate_hz = 15.0;   ///< > 0
  double latency_s = 0.0;  ///< >= 0
  std::string scene = "clean";  ///< for describe()
  bool render_thread = false;   ///< render on a thread of its own (else inside grab())
  bool hand_over_jpeg = false;  ///< deliver the JPEG bytes, not decoded planes
  /// sim.faults of kind camera: at at_s after start_ns the camera is bumped by amount px
  /// (SimCamera::bump), once each, in time order.
  std::vector<SimFault> camera_bumps;
  std::int64_t start_ns = 0;  ///< CLOCK_MONOTONIC ns the faults' times count from
};

class SimCameraSource final : public io::FrameSource {
 public:
  /// The true effector pose now, world mm.
  using PoseFn = std::function<Eigen::Vector2d()>;

  SimCameraSource(std::unique_ptr<sim::SimCamera> camera, PoseFn pose, SimCameraSourceOptions options);
  ~SimCameraSource() override;
  SimCameraSource(const SimCameraSource&) = delete;
  SimCameraSource& operator=(const SimCameraSource&) = delete;
  /// The camera and options of a config's sim.camera section and its camera faults (inline,
  /// decoded planes; the daemon sets render_thread and hand_over_jpeg, and start_ns: when its
  /// simulator started, else now).
  static Result<std::unique_ptr<SimCameraSource>> create(const Config& cfg, PoseFn pose,
                                                         bool render_thread = false, bool hand_over_jpeg = false,
                                                         std::int64_t start_ns = 0);

  /// Waits up to timeout_s for the next frame (else GrabStatus::timeout) and delivers it into
  /// `into` after exposure + latency_s; inline, this samples the pose, renders and encodes.
  /// A pose the camera cannot render (effector outside the image) is an error for that frame.
  Result<io::GrabStatus> grab(io::FrameBuffer& into, double timeout_s) override;
  /// "sim camera 1920x1080 @ 15 Hz (clean)"
  std::string describe() const override;
  /// Due frames that were not delivered: a render that ended after the next deadline (the
  /// machine too busy) skips the deadlines it missed; a consumer that does not take frames
  /// leaves the render thread without a free slot.
  std::uint64_t frames_lost() const override { return lost_.load(std::memory_order_relaxed); }

  const sim::SimCamera& camera() const { return *camera_; }
  /// Inline only: the JPEG bytes of the last frame (when not handed over), the pose it was
  /// rendered at.
  const std::vector<std::uint8_t>& last_jpeg() const { return jpeg_; }
  const Eigen::Vector2d& last_pose_mm() const { return last_pose_mm_; }

 private:
  /// A rendered frame on its way from the render thread to grab().
  struct Slot {
    std::vector<std::uint8_t> jpeg;
    std::int64_t exposure_ns = 0, ready_ns = 0;
    std::uint64_t sequence = 0;
    bool ok = false;
    std::array<char, 160> error{};
  };
  /// Waits for the next deadline (false: not within `until_ns`), counts the ones missed, and
  /// returns the exposure time and sequence number of the frame to take.
  bool next_exposure(std::int64_t until_ns, std::int64_t& exposure_ns, std::uint64_t& sequence);
  Result<void> render(std::int64_t exposure_ns, std::vector<std::uint8_t>& jpeg);
  /// The camera bumps due at this exposure (render thread, or grab()'s caller inline).
  Result<void> apply_due_bumps(std::int64_t exposure_ns);
  Result<io::GrabStatus> deliver(std::vector<std::uint8_t>& jpeg, io::FrameBuffer& into);
  Result<io::GrabStatus> grab_rendered(io::FrameBuffer& into, double timeout_s);
  void render_loop();

  std::unique_ptr<sim::SimCamera> camera_;
  PoseFn pose_;
  SimCameraSourceOptions options_;
  std::int64_t period_ns_ = 0;
  std::int64_t latency_ns_ = 0;
  std::int64_t next_due_ns_ = 0;
  std::uint64_t sequence_ = 0;
  std::size_t bumps_applied_ = 0;
  std::atomic<std::uint64_t> lost_{0};
  Eigen::Vector2d last_pose_mm_ = Eigen::Vector2d::Zero();
  std::vector<std::uint8_t> jpeg_;
  io::MjpegDecoder decoder_;

  // The render thread's hand-over: slot indices, rendered ones to grab(), used ones back.
  static constexpr std::uint32_t kSlots = 4;
  std::array<Slot, kSlots> slots_;
  SpscQueue<std::uint32_t> rendered_{kSlots};
  SpscQueue<std::uint32_t> free_{kSlots};
  std::atomic<std::uint32_t> rendered_count_{0};  // bumped per rendered slot: grab() waits on it (futex)
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace cdpr::runtime
