// The vision stage and the vision thread (daemon_impl.hpp).
#include "cdpr/runtime/vision_stage.hpp"

#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

void fill_landmarks(LandmarksSample& s, const vision::DetectionResult& r, const io::FrameBuffer& buf,
                    const control::EffectorMeasurement& m) {
  s.utime = io::monotonic_now_ns() / 1000;
  s.frame_utime = buf.capture_ns / 1000;
  s.frame_sequence = static_cast<std::int64_t>(buf.sequence);
  copy_text(s.mode, r.ok ? (r.tracked ? "track" : "full") : "lost");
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
}

}  // namespace

const vision::DetectionResult* VisionStage::decode_and_detect(io::FrameBuffer& buf, FrameTimes& t) {
  const int n = decode_windows_ ? detector_.tracking_windows(windows_) : 0;
  if (n > 0 && decoder_.decode_windows(buf.jpeg, std::span(windows_.data(), static_cast<std::size_t>(n)), buf)) {
    t.decoded_ns = io::monotonic_now_ns();
    const vision::DetectionResult& r = detector_.detect_windows(buf.view());
    if (!r.full_frame_needed) {
      t.partial = true;
      p_.frames_partial.fetch_add(1, std::memory_order_relaxed);
      return &r;
    }
  }
  // Tracking off or lost, or a partial decode that failed: the whole frame (which says why).
  if (!decoder_.decode(buf.jpeg, buf)) {
    p_.frames_corrupt.fetch_add(1, std::memory_order_relaxed);
    return nullptr;
  }
  t.decoded_ns = io::monotonic_now_ns();
  return &detector_.detect(buf.view());
}

bool VisionStage::step() {
  const std::optional<std::uint32_t> handle = p_.frames.try_pop();
  if (!handle) return false;
  io::FrameBuffer& buf = p_.pool->buffer(*handle);
  const std::int64_t t0 = io::monotonic_now_ns();
  FrameTimes times;
  times.capture_ns = buf.capture_ns;
  times.ready_ns = buf.ready_ns;
  times.handed_ns = p_.handed_ns[*handle];
  times.decoded_ns = t0;
  const vision::DetectionResult* found = buf.jpeg.empty() ? &detector_.detect(buf.view()) : decode_and_detect(buf, times);
  if (found == nullptr) {
    p_.pool->release(*handle);
    return true;
  }
  const vision::DetectionResult& r = *found;
  times.detected_ns = io::monotonic_now_ns();
  const double vision_s = static_cast<double>(times.detected_ns - t0) * 1e-9;
  p_.vision_stats.record(vision_s);
  p_.frames_processed.fetch_add(1, std::memory_order_relaxed);

  // The frame's times go out before its measurement: the state message that carries the
  // measurement reaches the telemetry thread after them.
  times.generation = generation_ + 1;
  (void)p_.frame_times.try_push(times);
  control::EffectorMeasurement& m = p_.measurement.write_slot();
  m.generation = ++generation_;
  m.frame_time_s = static_cast<double>(buf.capture_ns) * 1e-9;
  m.found = r.ok && r.has_effector;
  if (m.found) {
    m.pose_mm = Eigen::Vector2d(r.effector.position_mm.x, r.effector.position_mm.y);
    m.sigma_mm = Eigen::Vector2d(r.effector.sigma_mm.x, r.effector.sigma_mm.y);
  }
  p_.measurement.publish();

  LandmarksSample s;
  fill_landmarks(s, r, buf, m);
  s.vision_time_s = vision_s;
  if (image_tap_ != nullptr) (void)image_tap_->offer(buf, io::monotonic_now_ns());  // after the measurement is out
  p_.pool->release(*handle);
  if (!p_.landmarks.try_push(s)) p_.landmarks_dropped.fetch_add(1, std::memory_order_relaxed);
  return true;
}

// vision thread
void Daemon::Impl::run_vision() {
  name_this_thread("cdpr-vision");
  VisionStage stage(*detector, *pipe, cfg.capture.decode_windows, image_tap.get());
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    // Read the counter before looking: a frame pushed after the look changes it, so wait()
    // returns at once instead of missing the wake-up.
    const std::uint64_t seen = pipe->frames_ready.load(std::memory_order_acquire);
    if (!stage.step()) pipe->frames_ready.wait(seen, std::memory_order_acquire);  // futex: no spinning
  }
}

}  // namespace cdpr::runtime
