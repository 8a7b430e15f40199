// The capture and vision threads of the daemon (daemon_impl.hpp).
#include <algorithm>
#include <chrono>
#include <thread>

#include "cdpr/io/v4l2_camera.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {
double seconds_since(std::int64_t t0_ns) { return static_cast<double>(io::monotonic_now_ns() - t0_ns) * 1e-9; }
}  // namespace

// capture thread
void Daemon::Impl::run_capture() {
  auto* reopening = dynamic_cast<io::ReopeningSource*>(source.get());
  std::int64_t last_frame_ns = io::monotonic_now_ns();
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    const std::optional<std::uint32_t> handle = pool->acquire();
    if (!handle) {
      // Every buffer is in the ring or being measured: vision is behind. The ring drops the
      // oldest on the next push; until one comes back, wait briefly.
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    io::FrameBuffer& buf = pool->buffer(*handle);
    const std::int64_t t0 = io::monotonic_now_ns();
    const Result<io::GrabStatus> got = source->grab(buf, 0.1);
    const double grab_s = seconds_since(t0);
    if (got && *got == io::GrabStatus::frame) {
      capture_stats.record(grab_s);
      frames_captured.fetch_add(1, std::memory_order_relaxed);
      last_frame_ns = io::monotonic_now_ns();
      if (const auto dropped = frames->push_drop_oldest(*handle)) pool->release(*dropped);
      frames_ready.fetch_add(1, std::memory_order_release);
      frames_ready.notify_one();
      camera_status.set(reopening ? reopening->status() : std::string("ok"));
      continue;
    }
    pool->release(*handle);
    if (!got) {
      // Corrupt frame or device error: counted, reported, and the source carries on (a
      // ReopeningSource reopens the camera with back-off).
      frames_corrupt.fetch_add(1, std::memory_order_relaxed);
      camera_status.set("error: " + got.error().message);
      continue;
    }
    if (*got == io::GrabStatus::end) {
      camera_status.set("failed: the frame source ended");
      break;
    }
    if (reopening) {
      camera_reopens.store(reopening->reopens(), std::memory_order_relaxed);
      camera_status.set(reopening->status());
    } else if (static_cast<double>(io::monotonic_now_ns() - last_frame_ns) * 1e-9 > cfg.capture.frame_timeout_s) {
      camera_status.set("no frames for " + std::to_string(static_cast<int>(cfg.capture.frame_timeout_s)) + " s");
    }
  }
}

// vision thread
void Daemon::Impl::run_vision() {
  std::uint64_t generation = 0;
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    // Read the counter before looking: a frame pushed after the look changes it, so wait()
    // returns at once instead of missing the wake-up.
    const std::uint64_t seen = frames_ready.load(std::memory_order_acquire);
    const std::optional<std::uint32_t> handle = frames->try_pop();
    if (!handle) {
      frames_ready.wait(seen, std::memory_order_acquire);  // futex: no spinning, no allocation
      continue;
    }
    const io::FrameBuffer& buf = pool->buffer(*handle);
    const std::int64_t t0 = io::monotonic_now_ns();
    const vision::DetectionResult& r = detector->detect(buf.view());
    const double vision_s = seconds_since(t0);
    vision_stats.record(vision_s);
    frames_processed.fetch_add(1, std::memory_order_relaxed);

    EffectorMeasurement& m = measurement.write_slot();
    m.generation = ++generation;
    m.frame_time_s = static_cast<double>(buf.capture_ns) * 1e-9;
    m.found = r.ok && r.has_effector;
    if (m.found) {
      m.pose_mm = Eigen::Vector2d(r.effector.position_mm.x, r.effector.position_mm.y);
      m.sigma_mm = Eigen::Vector2d(r.effector.sigma_mm.x, r.effector.sigma_mm.y);
    }
    measurement.publish();

    LandmarksSample s;
    s.utime = io::monotonic_now_ns() / 1000;
    s.frame_utime = buf.capture_ns / 1000;
    s.frame_sequence = static_cast<std::int64_t>(buf.sequence);
    copy_text(s.mode, r.ok ? (r.tracked ? "track" : "full") : "lost");
    s.vision_time_s = vision_s;
    s.count = 0;
    if (r.ok) {
      for (const vision::LandmarkResult& l : r.landmarks) {
        if (s.count == LandmarksSample::kMaxLandmarks) break;
        LandmarksSample::Landmark& o = s.landmarks[static_cast<std::size_t>(s.count++)];
        copy_text(o.name, l.name);
        o.size_mm = l.measured_size_mm;
        o.center_px = {l.center_px.x, l.center_px.y};
        for (std::size_t k = 0; k < 4; ++k) o.corners_px[k] = {l.corners_px[k].x, l.corners_px[k].y};
      }
    }
    s.effector_valid = m.found;
    s.effector_mm = m.pose_mm;
    s.effector_sigma_mm = m.sigma_mm;
    if (m.found) s.effector_center_px = {r.effector.center_px.x, r.effector.center_px.y};
    pool->release(*handle);
    if (!landmarks.try_push(s)) landmarks_dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace cdpr::runtime
