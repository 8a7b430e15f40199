// The daemon's capture -> vision -> control -> link path does not allocate once running
// (DESIGN.md): a simulated camera frame decoded into a pooled buffer, detected (tracking), the
// measurement through the triple buffer into Controller::tick while a circle streams through
// the LinkProxy / LinkService pair to a link that executes at once. All on one thread, the
// way the threads would take turns; global operator new counts (test/alloc_counter.hpp).
#include <gtest/gtest.h>

#include <vector>

#include "alloc_counter.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/core/config.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/link_proxy.hpp"
#include "cdpr/runtime/triple_buffer.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::runtime {
namespace {

// Executes every move at once and reports it as the position (fixed storage, no allocation).
class InstantLink final : public MotionLink {
 public:
  InstantLink() {
    snap_.state = LinkState::idle;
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
  std::size_t queue_space() const override { return 8; }
  bool drained() const override { return true; }
  void feed_hold() override {}
  void resume() override {}
  void stop() override {}
  void emergency_stop() override {}
  Result<void> clear_fault() override { return {}; }
  const LinkSnapshot& snapshot() const override { return snap_; }

 private:
  LinkSnapshot snap_;
};

TEST(PipelineAllocation, FrameToMotionDoesNotAllocateOnceRunning) {
  const Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  auto cam = sim::SimCamera::create(cfg);
  ASSERT_TRUE(cam) << cam.error().message;
  std::vector<std::vector<std::uint8_t>> jpegs(6);
  for (std::size_t i = 0; i < jpegs.size(); ++i) {
    ASSERT_TRUE((*cam)->render_jpeg(Eigen::Vector2d(520.0 - 0.4 * static_cast<double>(i), 450.0 + 2.0 * static_cast<double>(i)), jpegs[i]));
  }
  auto pool = io::FramePool::create(4, 1920, 1080);
  ASSERT_TRUE(pool);
  io::MjpegDecoder decoder;
  auto det = vision::LandmarkDetector::create(cfg.vision);
  ASSERT_TRUE(det);
  TripleBuffer<EffectorMeasurement> latest;
  LinkChannel channel;
  InstantLink link;
  LinkService service(channel, link);
  LinkProxy proxy(channel, 0.5);
  Controller ctl(cfg, *RobotModel::create(cfg.robot, cfg.drives), proxy);

  std::uint64_t generation = 0;
  std::size_t frame = 0;
  double now = 1.0;
  // One control period; every 33rd a camera frame goes through capture and vision.
  auto step = [&](int k) {
    if (k % 33 == 0) {
      const std::uint32_t h = *(*pool)->acquire();
      io::FrameBuffer& buf = (*pool)->buffer(h);
      (void)decoder.decode(jpegs[frame++ % jpegs.size()], buf);
      buf.capture_ns = static_cast<std::int64_t>(now * 1e9);
      const vision::DetectionResult& r = det->detect(buf.view());
      EffectorMeasurement& m = latest.write_slot();
      m.generation = ++generation;
      m.frame_time_s = now;
      m.found = r.ok && r.has_effector;
      m.pose_mm = Eigen::Vector2d(r.effector.position_mm.x, r.effector.position_mm.y);
      latest.publish();
      (*pool)->release(h);
    }
    service.service_once();
    ctl.tick(now, *latest.read().value);
    now += 0.002;
  };
  for (int k = 0; k < 200; ++k) step(k);  // warm up: tracking found, first status
  auto c = parse_command(1, "circle", std::vector<double>{470, 450, 50}, "");
  ASSERT_TRUE(c);
  ASSERT_TRUE(ctl.submit(*c, now).accepted);  // planning allocates: that is command handling
  for (int k = 0; k < 200; ++k) step(k);      // streaming warmed up
  ASSERT_EQ(ctl.status().mode, Mode::moving);
  long allocations = 0;
  {
    const test::AllocationGate gate;
    for (int k = 0; k < 500; ++k) step(k);
    allocations = gate.count();
  }
  EXPECT_EQ(ctl.status().mode, Mode::moving) << ctl.status().fault_reason;
  EXPECT_GT(generation, 15u);
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace cdpr::runtime
