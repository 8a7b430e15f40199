// The simulated webcam as a FrameSource (capture.source sim): frames of the robot at its TRUE
// pose (sim/sim_camera.hpp), paced at sim.camera.rate_hz on absolute CLOCK_MONOTONIC deadlines
// (no drift), each exposed at its deadline: the pose callback is sampled then, capture_ns is
// that instant, and the frame is rendered, JPEG-encoded and decoded by io::MjpegDecoder exactly
// as a webcam's MJPEG frame, then held back until exposure + latency_s (latency compensation
// tests). `sequence` counts frames from 0. No heap allocation per frame once warmed.
// Threads: the capture thread; the pose callback runs on it (it must be safe to call from there).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/config/config.hpp"
#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/sim/sim_camera.hpp"

namespace cdpr::runtime {

struct SimCameraSourceOptions {
  double rate_hz = 15.0;   ///< > 0
  double latency_s = 0.0;  ///< >= 0
  std::string scene = "clean";  ///< for describe()
};

class SimCameraSource final : public io::FrameSource {
 public:
  /// The true effector pose now, world mm.
  using PoseFn = std::function<Eigen::Vector2d()>;

  SimCameraSource(std::unique_ptr<sim::SimCamera> camera, PoseFn pose, SimCameraSourceOptions options);
  /// The camera and options of a config's sim.camera section.
  static Result<std::unique_ptr<SimCameraSource>> create(const Config& cfg, PoseFn pose);

  /// Waits for the next frame's exposure time (up to timeout_s; else GrabStatus::timeout), then
  /// samples the pose, renders, encodes and decodes into `into`, and returns after latency_s.
  /// A pose the camera cannot render (effector outside the image) is an error for that frame.
  Result<io::GrabStatus> grab(io::FrameBuffer& into, double timeout_s) override;
  /// "sim camera 1920x1080 @ 15 Hz (clean)"
  std::string describe() const override;

  const sim::SimCamera& camera() const { return *camera_; }
  /// The JPEG bytes of the last frame.
  const std::vector<std::uint8_t>& last_jpeg() const { return jpeg_; }
  /// The pose the last frame was rendered at.
  const Eigen::Vector2d& last_pose_mm() const { return last_pose_mm_; }

 private:
  std::unique_ptr<sim::SimCamera> camera_;
  PoseFn pose_;
  SimCameraSourceOptions options_;
  std::int64_t period_ns_ = 0;
  std::int64_t latency_ns_ = 0;
  std::int64_t next_due_ns_ = 0;
  std::uint64_t sequence_ = 0;
  Eigen::Vector2d last_pose_mm_ = Eigen::Vector2d::Zero();
  std::vector<std::uint8_t> jpeg_;
  io::MjpegDecoder decoder_;
};

}  // namespace cdpr::runtime
