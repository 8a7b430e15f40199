#include "cdpr/runtime/sim_camera_source.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include "cdpr/core/clock.hpp"

namespace cdpr::runtime {

SimCameraSource::SimCameraSource(std::unique_ptr<sim::SimCamera> camera, PoseFn pose, SimCameraSourceOptions options)
    : camera_(std::move(camera)), pose_(std::move(pose)), options_(std::move(options)) {
  const double rate = options_.rate_hz > 0 && std::isfinite(options_.rate_hz) ? options_.rate_hz : 15.0;
  period_ns_ = std::max<std::int64_t>(1, std::llround(1e9 / rate));
  latency_ns_ = std::llround(std::clamp(options_.latency_s, 0.0, 10.0) * 1e9);
  // A 1080p frame at quality 85 is a few hundred kB; room for a noisy one up front.
  jpeg_.reserve(2u << 20);
}

Result<std::unique_ptr<SimCameraSource>> SimCameraSource::create(const Config& cfg, PoseFn pose) {
  if (!pose) return fail("sim camera: no pose callback");
  auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  if (!cam) return std::unexpected(cam.error());
  SimCameraSourceOptions o;
  o.rate_hz = cfg.sim.camera.rate_hz;
  o.latency_s = cfg.sim.camera.latency_s;
  o.scene = cfg.sim.camera.scene;
  return std::make_unique<SimCameraSource>(std::move(*cam), std::move(pose), std::move(o));
}

std::string SimCameraSource::describe() const {
  char buf[128];
  std::snprintf(buf, sizeof buf, "sim camera %dx%d @ %g Hz (%s)", camera_->spec().camera.width_px,
                camera_->spec().camera.height_px, 1e9 / static_cast<double>(period_ns_), options_.scene.c_str());
  return buf;
}

Result<io::GrabStatus> SimCameraSource::grab(io::FrameBuffer& into, double timeout_s) {
  const std::int64_t now = io::monotonic_now_ns();
  if (next_due_ns_ == 0) next_due_ns_ = now;
  const std::int64_t wait_ns = next_due_ns_ - now;
  const auto timeout_ns = static_cast<std::int64_t>(std::max(0.0, timeout_s) * 1e9);
  if (wait_ns > timeout_ns) {
    sleep_until_ns(now + timeout_ns);
    return io::GrabStatus::timeout;
  }
  if (wait_ns > 0) sleep_until_ns(next_due_ns_);
  // The exposure: the deadline itself when on time (absolute pacing, no drift); when late (a
  // slow consumer) the moment it really happens, and the schedule restarts from there, as a
  // camera drops frames rather than bursting to catch up.
  const std::int64_t exposure_ns = wait_ns > 0 ? next_due_ns_ : io::monotonic_now_ns();
  next_due_ns_ = exposure_ns + period_ns_;
  last_pose_mm_ = pose_();
  const std::uint64_t seq = sequence_++;
  auto rendered = camera_->render_jpeg(last_pose_mm_, jpeg_);
  if (!rendered) return std::unexpected(rendered.error());
  if (auto d = decoder_.decode(jpeg_, into); !d) return std::unexpected(d.error());
  into.capture_ns = exposure_ns;
  into.sequence = seq;
  if (latency_ns_ > 0) sleep_until_ns(exposure_ns + latency_ns_);
  return io::GrabStatus::frame;
}

}  // namespace cdpr::runtime
