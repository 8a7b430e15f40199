// The capture stage and the capture thread (daemon_impl.hpp).
#include "cdpr/runtime/capture_stage.hpp"

#include <chrono>
#include <thread>

#include "daemon_impl.hpp"

namespace cdpr::runtime {

CaptureStage::CaptureStage(io::FrameSource& source, Pipeline& pipeline, double frame_timeout_s)
    : source_(source), p_(pipeline), frame_timeout_s_(frame_timeout_s), last_frame_ns_(io::monotonic_now_ns()) {
  publish(source_status());
}

io::SourceStatus CaptureStage::source_status() const {
  io::SourceStatus s = source_.status();
  s.frames_lost = source_.frames_lost();
  return s;
}

void CaptureStage::publish(const io::SourceStatus& s) {
  if (s == published_) return;
  published_ = s;
  p_.camera.publish(s);
}

CaptureStage::Step CaptureStage::step(double grab_timeout_s) {
  const std::optional<std::uint32_t> handle = p_.pool->acquire();
  if (!handle) return Step::no_buffer;
  io::FrameBuffer& buf = p_.pool->buffer(*handle);
  const std::int64_t t0 = io::monotonic_now_ns();
  const Result<io::GrabStatus> got = source_.grab(buf, grab_timeout_s);
  const std::int64_t t1 = io::monotonic_now_ns();
  if (got && *got == io::GrabStatus::frame) {
    p_.capture_stats.record(static_cast<double>(t1 - t0) * 1e-9);
    p_.frames_captured.fetch_add(1, std::memory_order_relaxed);
    last_frame_ns_ = t1;
    p_.handed_ns[*handle] = t1;
    if (const auto dropped = p_.frames.push_drop_oldest(*handle)) p_.pool->release(*dropped);
    p_.frames_ready.fetch_add(1, std::memory_order_release);
    p_.frames_ready.notify_one();
    publish(source_status());
    return Step::frame;
  }
  p_.pool->release(*handle);
  io::SourceStatus s = source_status();
  if (!got) {
    // Corrupt frame or device error: counted, reported, and the source carries on (a
    // ReopeningSource reopens the camera with back-off).
    p_.frames_corrupt.fetch_add(1, std::memory_order_relaxed);
    s.state = io::SourceStatus::State::error;
    s.set_detail(got.error().message);
    publish(s);
    return Step::error;
  }
  if (*got == io::GrabStatus::end) {
    s.state = io::SourceStatus::State::ended;
    publish(s);
    return Step::end;
  }
  if (!s.watches_silence && static_cast<double>(t1 - last_frame_ns_) * 1e-9 > frame_timeout_s_) {
    s.state = io::SourceStatus::State::no_frames;
    s.seconds = frame_timeout_s_;
    publish(s);
  } else if (s.watches_silence) {
    publish(s);
  }
  return Step::timeout;
}

// capture thread
void Daemon::Impl::run_capture() {
  name_this_thread("cdpr-capture");
  CaptureStage stage(*source, *pipe, cfg.capture.frame_timeout_s);
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    const CaptureStage::Step s = stage.step();
    // No free buffer: the ring drops the oldest on the next push; until one comes back, wait.
    if (s == CaptureStage::Step::no_buffer) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (s == CaptureStage::Step::end) break;
  }
}

}  // namespace cdpr::runtime
