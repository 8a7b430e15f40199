#include "cdpr/runtime/sim_camera_source.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include "cdpr/core/clock.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

// Waits while `word` still holds `seen`, at most timeout_ns (a futex: no lock, no spinning).
void futex_wait_for(std::atomic<std::uint32_t>& word, std::uint32_t seen, std::int64_t timeout_ns) {
  timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000), static_cast<long>(timeout_ns % 1'000'000'000)};
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT_PRIVATE, seen, &ts, nullptr, 0);
}

void futex_wake(std::atomic<std::uint32_t>& word) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

}  // namespace

SimCameraSource::SimCameraSource(std::unique_ptr<sim::SimCamera> camera, PoseFn pose, SimCameraSourceOptions options)
    : camera_(std::move(camera)), pose_(std::move(pose)), options_(std::move(options)) {
  const double rate = options_.rate_hz > 0 && std::isfinite(options_.rate_hz) ? options_.rate_hz : 15.0;
  period_ns_ = std::max<std::int64_t>(1, std::llround(1e9 / rate));
  latency_ns_ = std::llround(std::clamp(options_.latency_s, 0.0, 10.0) * 1e9);
  // A 1080p frame at quality 85 is a few hundred kB; room for a noisy one up front.
  jpeg_.reserve(2u << 20);
  if (options_.render_thread) {
    for (std::uint32_t i = 0; i < kSlots; ++i) {
      slots_[i].jpeg.reserve(2u << 20);
      (void)free_.try_push(i);
    }
  }
}

SimCameraSource::~SimCameraSource() {
  stop_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
}

Result<std::unique_ptr<SimCameraSource>> SimCameraSource::create(const Config& cfg, PoseFn pose, bool render_thread,
                                                                 bool hand_over_jpeg, std::int64_t start_ns) {
  if (!pose) return fail("sim camera: no pose callback");
  auto cam = sim::SimCamera::create(sim_nominal_robot(cfg), sim_nominal_drives(cfg), cfg.vision, cfg.sim);
  if (!cam) return std::unexpected(cam.error());
  SimCameraSourceOptions o;
  o.rate_hz = cfg.sim.camera.rate_hz;
  o.latency_s = cfg.sim.camera.latency_s;
  o.scene = cfg.sim.camera.scene;
  o.render_thread = render_thread;
  o.hand_over_jpeg = hand_over_jpeg;
  for (const SimFault& f : cfg.sim.faults) {
    if (f.kind == SimFault::Kind::camera) o.camera_bumps.push_back(f);
  }
  std::stable_sort(o.camera_bumps.begin(), o.camera_bumps.end(),
                   [](const SimFault& a, const SimFault& b) { return a.at_s < b.at_s; });
  o.start_ns = start_ns > 0 ? start_ns : io::monotonic_now_ns();
  return std::make_unique<SimCameraSource>(std::move(*cam), std::move(pose), std::move(o));
}

std::string SimCameraSource::describe() const {
  char buf[128];
  std::snprintf(buf, sizeof buf, "sim camera %dx%d @ %g Hz (%s)", camera_->spec().camera.width_px,
                camera_->spec().camera.height_px, 1e9 / static_cast<double>(period_ns_), options_.scene.c_str());
  return buf;
}

bool SimCameraSource::next_exposure(std::int64_t until_ns, std::int64_t& exposure_ns, std::uint64_t& sequence) {
  const std::int64_t now = io::monotonic_now_ns();
  if (next_due_ns_ == 0) next_due_ns_ = now;
  const std::int64_t wait_ns = next_due_ns_ - now;
  if (next_due_ns_ > until_ns) {
    sleep_until_ns(std::min(until_ns, next_due_ns_));
    return false;
  }
  if (wait_ns > 0) sleep_until_ns(next_due_ns_);
  // The exposure: the deadline itself when on time (absolute pacing, no drift); when late (a
  // slow consumer or a busy machine) the moment it really happens, and the schedule restarts
  // from there, as a camera drops frames rather than bursting to catch up. The deadlines that
  // passed meanwhile are frames lost.
  exposure_ns = wait_ns > 0 ? next_due_ns_ : io::monotonic_now_ns();
  if (wait_ns < 0) lost_.fetch_add(static_cast<std::uint64_t>(-wait_ns / period_ns_), std::memory_order_relaxed);
  next_due_ns_ = exposure_ns + period_ns_;
  sequence = sequence_++;
  return true;
}

Result<void> SimCameraSource::render(std::int64_t exposure_ns, std::vector<std::uint8_t>& jpeg) {
  if (auto b = apply_due_bumps(exposure_ns); !b) return b;
  last_pose_mm_ = pose_();  // sampled now, at the exposure
  return camera_->render_jpeg(last_pose_mm_, jpeg);
}

Result<void> SimCameraSource::apply_due_bumps(std::int64_t exposure_ns) {
  const double t_s = static_cast<double>(exposure_ns - options_.start_ns) * 1e-9;
  while (bumps_applied_ < options_.camera_bumps.size() && options_.camera_bumps[bumps_applied_].at_s <= t_s) {
    const SimFault& f = options_.camera_bumps[bumps_applied_++];
    if (auto ok = camera_->bump(f.amount); !ok) return ok;
  }
  return {};
}

Result<io::GrabStatus> SimCameraSource::deliver(std::vector<std::uint8_t>& jpeg, io::FrameBuffer& into) {
  if (options_.hand_over_jpeg) {
    into.jpeg.swap(jpeg);  // no copy: the buffer's old bytes become the next frame's storage
  } else {
    into.jpeg.clear();
    if (auto d = decoder_.decode(jpeg, into); !d) return std::unexpected(d.error());
  }
  if (latency_ns_ > 0) sleep_until_ns(into.capture_ns + latency_ns_);
  return io::GrabStatus::frame;
}

Result<io::GrabStatus> SimCameraSource::grab(io::FrameBuffer& into, double timeout_s) {
  if (options_.render_thread) return grab_rendered(into, timeout_s);
  const std::int64_t now = io::monotonic_now_ns();
  const auto timeout_ns = static_cast<std::int64_t>(std::max(0.0, timeout_s) * 1e9);
  std::int64_t exposure_ns = 0;
  std::uint64_t seq = 0;
  if (!next_exposure(now + timeout_ns, exposure_ns, seq)) return io::GrabStatus::timeout;
  auto rendered = render(exposure_ns, jpeg_);
  if (!rendered) return std::unexpected(rendered.error());
  into.capture_ns = exposure_ns;
  into.ready_ns = io::monotonic_now_ns();
  into.sequence = seq;
  return deliver(jpeg_, into);
}

Result<io::GrabStatus> SimCameraSource::grab_rendered(io::FrameBuffer& into, double timeout_s) {
  // Started by the first grab: frames rendered before anyone takes them would only be lost.
  if (!thread_.joinable()) thread_ = std::thread([this] { render_loop(); });
  const std::int64_t deadline = io::monotonic_now_ns() + static_cast<std::int64_t>(std::max(0.0, timeout_s) * 1e9);
  std::uint32_t k = 0;
  for (;;) {
    // Read the counter before looking: a slot pushed after the look changes it, so the wait
    // returns at once instead of missing the wake-up.
    const std::uint32_t seen = rendered_count_.load(std::memory_order_acquire);
    if (rendered_.try_pop(k)) break;
    const std::int64_t left = deadline - io::monotonic_now_ns();
    if (left <= 0) return io::GrabStatus::timeout;
    futex_wait_for(rendered_count_, seen, left);
  }
  Slot& s = slots_[k];
  into.capture_ns = s.exposure_ns;
  into.ready_ns = s.ready_ns;
  into.sequence = s.sequence;
  Result<io::GrabStatus> out = s.ok ? deliver(s.jpeg, into) : Result<io::GrabStatus>(fail(s.error.data()));
  (void)free_.try_push(k);
  return out;
}

void SimCameraSource::render_loop() {
  name_this_thread("cdpr-simcam");
  while (!stop_.load(std::memory_order_relaxed)) {
    std::int64_t exposure_ns = 0;
    std::uint64_t seq = 0;
    // Short waits, so the destructor is not kept waiting a whole frame period.
    if (!next_exposure(io::monotonic_now_ns() + 20'000'000, exposure_ns, seq)) continue;
    std::uint32_t k = 0;
    if (!free_.try_pop(k)) {  // every slot waits for the consumer: this frame is lost
      lost_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    Slot& s = slots_[k];
    const Result<void> r = render(exposure_ns, s.jpeg);
    s.ok = r.has_value();
    if (!s.ok) copy_text(s.error, r.error().message);
    s.exposure_ns = exposure_ns;
    s.ready_ns = io::monotonic_now_ns();
    s.sequence = seq;
    (void)rendered_.try_push(k);
    rendered_count_.fetch_add(1, std::memory_order_release);
    futex_wake(rendered_count_);
  }
}

}  // namespace cdpr::runtime
