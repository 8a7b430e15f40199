// The daemon's capture -> vision -> control -> link path neither allocates nor locks once
// running (DESIGN.md). The daemon's own stages run here, one step each the way their threads
// take turns: CaptureStage (a FrameSource decoding MJPEG frames of the simulated camera into
// the pool, the ring, the camera status slot), VisionStage (detection with tracking, the
// measurement triple buffer, the landmarks queue, the copy for the user's view),
// ControlStage (the command queue,
// Controller::tick with its worker, the state queue) streaming a circle through the LinkProxy /
// LinkService pair to a link that executes at once. Global operator new is counted
// (test/alloc_counter.hpp) and so is pthread_mutex_lock, interposed below: every std::mutex,
// std::condition_variable wait and C library lock taken through it is seen.
#include <dlfcn.h>
#include <pthread.h>

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <mutex>
#include <vector>

#include "alloc_counter.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/capture_stage.hpp"
#include "cdpr/runtime/control_stage.hpp"
#include "cdpr/runtime/image_tap.hpp"
#include "cdpr/runtime/link_proxy.hpp"
#include "cdpr/runtime/pipeline.hpp"
#include "cdpr/runtime/vision_stage.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/vision/detector.hpp"

namespace {
thread_local bool t_count_locks = false;
std::atomic<long> g_locks{0};
using LockFn = int (*)(pthread_mutex_t*);
std::atomic<LockFn> g_real_lock{nullptr};
}  // namespace

// Interposes the C library's pthread_mutex_lock for this test binary (exported to the shared
// libraries by the link option in test/CMakeLists.txt): counts the calls made while the calling
// thread has t_count_locks set, then forwards.
extern "C" int pthread_mutex_lock(pthread_mutex_t* m) {
  LockFn real = g_real_lock.load(std::memory_order_relaxed);
  if (real == nullptr) {
    real = reinterpret_cast<LockFn>(dlsym(RTLD_NEXT, "pthread_mutex_lock"));
    g_real_lock.store(real, std::memory_order_relaxed);
  }
  if (t_count_locks) g_locks.fetch_add(1, std::memory_order_relaxed);
  return real(m);
}

namespace cdpr::runtime {
namespace {

/// Counts pthread_mutex_lock calls on this thread from construction to count().
class LockGate {
 public:
  LockGate() {
    g_locks = 0;
    t_count_locks = true;
  }
  ~LockGate() { t_count_locks = false; }
  LockGate(const LockGate&) = delete;
  LockGate& operator=(const LockGate&) = delete;
  long count() const { return g_locks.load(); }
};

// Executes every move at once and reports it as the position (fixed storage, no allocation).
class InstantLink final : public control::MotionLink {
 public:
  InstantLink() {
    snap_.state = control::LinkState::idle;
    snap_.position_valid = true;
  }
  void poll() override { ++snap_.stats.status_reports; }
  Result<void> queue_move(const std::array<double, 4>& axis_mm, double) override {
    snap_.reported_axis_mm = axis_mm;
    snap_.commanded_axis_mm = axis_mm;
    ++snap_.stats.lines_sent;
    return {};
  }
  Result<void> queue_wait_idle() override { return {}; }
  Result<void> queue_rotary_move(double angle_deg, double) override {
    snap_.rotary_valid = true;
    snap_.reported_rotary_deg = angle_deg;
    ++rotary_moves;
    return {};
  }
  std::atomic<int> rotary_moves{0};
  std::size_t queue_space() const override { return 8; }
  bool drained() const override { return true; }
  void feed_hold() override {}
  void resume() override {}
  void stop() override {}
  void emergency_stop() override {}
  Result<void> clear_fault() override { return {}; }
  const control::LinkSnapshot& snapshot() const override { return snap_; }

 private:
  control::LinkSnapshot snap_;
};

// The simulated camera's MJPEG frames, stamped with the test's clock and handed over as JPEG
// bytes, as the daemon's simulated camera does: the vision stage decodes them (only the tracking
// windows, once tracking). With decode_here, decoded by the source as a webcam's are.
class ReplaySource final : public io::FrameSource {
 public:
  ReplaySource(std::vector<std::vector<std::uint8_t>> jpegs, const std::int64_t* now_ns, bool decode_here)
      : jpegs_(std::move(jpegs)), now_ns_(now_ns), decode_here_(decode_here) {}
  Result<io::GrabStatus> grab(io::FrameBuffer& into, double) override {
    const std::vector<std::uint8_t>& j = jpegs_[next_ % jpegs_.size()];
    if (!decode_here_) {
      into.jpeg.assign(j.begin(), j.end());  // the buffer keeps its capacity: no allocation once warmed
    } else if (auto r = decoder_.decode(j, into); !r) {
      return fail(r.error().message);
    }
    into.capture_ns = *now_ns_;
    into.sequence = next_++;
    return io::GrabStatus::frame;
  }
  std::string describe() const override { return "replay"; }

 private:
  std::vector<std::vector<std::uint8_t>> jpegs_;
  const std::int64_t* now_ns_;
  bool decode_here_;
  io::MjpegDecoder decoder_;
  std::uint64_t next_ = 0;
};

TEST(PipelineLocks, TheLockCounterSeesAMutex) {
  std::mutex m;
  long locks = 0;
  {
    const LockGate gate;
    m.lock();
    m.unlock();
    locks = gate.count();
  }
  EXPECT_EQ(locks, 1);
}

void frame_to_motion_does_not_allocate_or_lock(bool decode_in_source) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(cam) << cam.error().message;
  std::vector<std::vector<std::uint8_t>> jpegs(6);
  for (std::size_t i = 0; i < jpegs.size(); ++i) {
    ASSERT_TRUE((*cam)->render_jpeg(Eigen::Vector2d(520.0 - 0.4 * static_cast<double>(i), 450.0 + 2.0 * static_cast<double>(i)), jpegs[i]));
  }
  auto pool = io::FramePool::create(4, 1920, 1080);
  ASSERT_TRUE(pool);
  Pipeline pipe(std::move(*pool), 1.0 / cfg.control.loop_rate_hz);
  std::int64_t now_ns = 1'000'000'000;
  ReplaySource source(std::move(jpegs), &now_ns, decode_in_source);
  auto det = vision::LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(det);
  LinkChannel channel;
  InstantLink link;
  LinkService service(channel, link);
  LinkProxy proxy(channel, 0.5);

  CaptureStage capture(source, pipe, cfg.capture.frame_timeout_s);
  // The user's view's copy of the frame, at a rate that makes every frame a copy.
  ImageTap image_tap(1000.0, 1920, 1080);
  VisionStage vision(*det, pipe, true, &image_tap);
  ControlStage control(cfg, *RobotModel::create(cfg.robot, cfg.drives), proxy, pipe, "");
  // One control period; every 33rd a camera frame goes through capture and vision.
  int frames_missed = 0;
  auto step = [&](int k) {
    if (k % 33 == 0) {
      if (capture.step() != CaptureStage::Step::frame) ++frames_missed;
      if (!vision.step()) ++frames_missed;
    }
    service.service_once();  // the link thread's turn
    control.step(now_ns);
    now_ns += 2'000'000;
  };
  for (int k = 0; k < 200; ++k) step(k);  // warm up: tracking found, first status
  auto c = control::parse_command(1, "circle", std::vector<double>{470, 450, 50}, "");
  ASSERT_TRUE(c);
  ASSERT_TRUE(pipe.commands.try_push(*c));  // as the telemetry thread hands it over
  for (int k = 0; k < 200; ++k) step(k);    // planned (that allocates: command handling), streaming
  ASSERT_EQ(control.controller().status().mode, control::Mode::moving) << control.controller().status().finished_reason;
  long allocations = 0, locks = 0;
  {
    const test::AllocationGate gate;
    const LockGate lock_gate;
    for (int k = 0; k < 500; ++k) step(k);
    allocations = gate.count();
    locks = lock_gate.count();
  }
  EXPECT_EQ(control.controller().status().mode, control::Mode::moving) << control.controller().status().fault_reason;
  EXPECT_EQ(frames_missed, 0);
  EXPECT_GT(pipe.frames_processed.load(), 25u);
  EXPECT_NE(image_tap.take(), nullptr);  // copies were made (every frame offered)
  EXPECT_GT(control.controller().status().measurement_generation, 15u);
  EXPECT_TRUE(control.controller().status().measured_valid);
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(locks, 0);
  // JPEG handed over: the vision stage decoded the tracked frames in part.
  if (decode_in_source) {
    EXPECT_EQ(pipe.frames_partial.load(), 0u);
  } else {
    EXPECT_GT(pipe.frames_partial.load(), 25u);
  }
}

TEST(PipelineAllocation, FrameToMotionDoesNotAllocateOrLockOnceRunningJpegDecodedInTheVisionStage) {
  frame_to_motion_does_not_allocate_or_lock(false);
}

TEST(PipelineAllocation, FrameToMotionDoesNotAllocateOrLockOnceRunningFramesDecodedInTheSource) {
  frame_to_motion_does_not_allocate_or_lock(true);
}

// A scan between its goto and its grab (the section measured at rest, the rotary axis turned,
// the settle wait): the control thread neither allocates nor locks. The head camera's frame and
// the files are the scan worker's (its own thread; not reached in the counted window).
TEST(PipelineAllocation, ScanBetweenGotoAndGrabDoesNotAllocateOrLock) {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  cfg.scan.settle_s = 2.0;
  const Eigen::Vector2d at = cfg.scan.pose_for(6.0);
  auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(cam) << cam.error().message;
  std::vector<std::vector<std::uint8_t>> jpegs(4);
  for (std::size_t i = 0; i < jpegs.size(); ++i) {
    ASSERT_TRUE((*cam)->render_jpeg(at + Eigen::Vector2d(0.004 * static_cast<double>(i), 0.0), jpegs[i]));
  }
  auto pool = io::FramePool::create(4, 1920, 1080);
  ASSERT_TRUE(pool);
  Pipeline pipe(std::move(*pool), 1.0 / cfg.control.loop_rate_hz);
  std::int64_t now_ns = 1'000'000'000;
  ReplaySource source(std::move(jpegs), &now_ns, false);
  auto det = vision::LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(det);
  LinkChannel channel;
  InstantLink link;
  LinkService service(channel, link);
  LinkProxy proxy(channel, 0.5);
  CaptureStage capture(source, pipe, cfg.capture.frame_timeout_s);
  VisionStage vision(*det, pipe, true, nullptr);
  std::atomic<int> grabs{0};
  ScanCaptureFn head = [&grabs](const ScanRequest&) -> Result<ScanImage> {
    ++grabs;
    return ScanImage{4, 4, std::vector<std::uint8_t>(16, 0)};
  };
  ControlStage control(cfg, *RobotModel::create(cfg.robot, cfg.drives), proxy, pipe, "", true, head);
  auto step = [&](int k) {
    if (k % 33 == 0) {
      (void)capture.step();
      (void)vision.step();
    }
    service.service_once();
    control.step(now_ns);
    now_ns += 2'000'000;
  };
  const std::string dir = testing::TempDir() + "/scan_alloc";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/plan.csv") << "image,offset_mm,angle_deg\na.png,6,0\nb.png,6,45\n";
  auto c = control::parse_command(7, "scan", {}, control::scan_command_text(dir + "/plan.csv", dir + "/out"));
  ASSERT_TRUE(c) << c.error().message;
  load_scan_plan(*c);  // as the telemetry thread does
  ASSERT_EQ(c->points.size(), 2u) << c->points_error;
  for (int k = 0; k < 200; ++k) step(k);  // tracking found
  ASSERT_TRUE(pipe.commands.try_push(*c));
  // Until the section's goto ended (its planning allocates: command handling).
  int k = 0;
  for (; k < 20000 && !(control.controller().status().finished_id < 0); ++k) step(k);
  ASSERT_LT(control.controller().status().finished_id, 0) << control.controller().status().finished_reason;
  long allocations = 0, locks = 0;
  {
    const test::AllocationGate gate;
    const LockGate lock_gate;
    for (int i = 0; i < 700; ++i) step(k++);  // measuring (5 frames), turning, 0.9 s of the 2 s settle
    allocations = gate.count();
    locks = lock_gate.count();
  }
  EXPECT_EQ(link.rotary_moves.load(), 1);  // the window did reach the rotary move and its settle
  EXPECT_EQ(grabs.load(), 0);
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(locks, 0);
  for (int i = 0; i < 3000 && grabs.load() < 2; ++i) step(k++);
  EXPECT_EQ(grabs.load(), 2);
}

}  // namespace
}  // namespace cdpr::runtime
