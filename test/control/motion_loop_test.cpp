// The motion loop's logic against a test double of MotionLink: it feeds every segment in order
// without queueing more than control.max_queued_lines, ends with a wait-for-idle marker, and
// handles stop, emergency stop (latched until cleared) and link faults.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "cdpr/control/motion_loop.hpp"
#include "cdpr/runtime/motion_run.hpp"

namespace cdpr::control {
namespace {

// A board that executes `per_poll` lines per poll() and reports the last executed target.
class FakeLink final : public MotionLink {
 public:
  std::vector<std::array<double, 4>> received;
  std::size_t executed = 0;
  std::size_t per_poll = 2;
  std::size_t max_pending_seen = 0;
  int wait_markers = 0;
  bool stop_seen = false;

  void poll() override {
    if (snap_.state == LinkState::stopping) {
      queue_.clear();
      snap_.state = LinkState::idle;
    }
    for (std::size_t k = 0; k < per_poll && !queue_.empty(); ++k) {
      if (queue_.front().second) {
        ++wait_markers;
      } else {
        snap_.reported_axis_mm = queue_.front().first;
        ++executed;
      }
      queue_.erase(queue_.begin());
      ++snap_.stats.acks_ok;
    }
    snap_.position_valid = true;
    ++snap_.stats.status_reports;
    snap_.lines_pending = queue_.size();
    if (snap_.fault == LinkFault::none && snap_.state != LinkState::stopping) {
      snap_.state = queue_.empty() ? LinkState::idle : LinkState::running;
    }
  }
  Result<void> queue_move(const std::array<double, 4>& axis_mm, double feed) override {
    if (snap_.fault != LinkFault::none) return fail("fault");
    if (feed <= 0) return fail("bad feed");
    queue_.emplace_back(axis_mm, false);
    received.push_back(axis_mm);
    snap_.commanded_axis_mm = axis_mm;
    snap_.lines_pending = queue_.size();
    max_pending_seen = std::max(max_pending_seen, queue_.size());
    return {};
  }
  Result<void> queue_wait_idle() override {
    queue_.emplace_back(std::array<double, 4>{}, true);
    snap_.lines_pending = queue_.size();
    return {};
  }
  std::size_t queue_space() const override { return snap_.fault == LinkFault::none ? 100 : 0; }
  bool drained() const override { return queue_.empty(); }
  void feed_hold() override {}
  void resume() override {}
  void stop() override {
    stop_seen = true;
    snap_.state = LinkState::stopping;
  }
  void emergency_stop() override {
    queue_.clear();
    latch(LinkFault::emergency_stop, "emergency stop");
  }
  Result<void> clear_fault() override {
    snap_.fault = LinkFault::none;
    snap_.fault_reason.clear();
    snap_.state = LinkState::idle;
    return {};
  }
  const LinkSnapshot& snapshot() const override { return snap_; }
  void latch(LinkFault f, const std::string& why) {
    snap_.fault = f;
    snap_.fault_reason = why;
    snap_.state = LinkState::fault;
  }

 private:
  std::vector<std::pair<std::array<double, 4>, bool>> queue_;
  LinkSnapshot snap_;
};

std::vector<CableSegment> segments(int n) {
  std::vector<CableSegment> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    auto& s = v[static_cast<std::size_t>(i)];
    s.axis_mm = {i + 1.0, -(i + 1.0), 0.5 * i, 0.0};
    s.feed_mm_min = 1200;
    s.duration_s = 0.01;
    s.end_time_s = 0.01 * (i + 1);
  }
  return v;
}

ControlConfig control(int max_queued) {
  ControlConfig c;
  c.loop_rate_hz = 1000;
  c.max_queued_lines = max_queued;
  return c;
}

TEST(MotionLoop, FeedsEverySegmentInOrderWithinTheQueueCap) {
  FakeLink link;
  MotionLoop loop(link, control(4));
  const auto segs = segments(50);
  ASSERT_TRUE(loop.start(segs));
  double t = 0;
  for (int i = 0; i < 200 && loop.state() != MotionLoopState::done; ++i) loop.tick(t += 0.002);
  EXPECT_EQ(loop.state(), MotionLoopState::done);
  ASSERT_EQ(link.received.size(), segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i) EXPECT_EQ(link.received[i], segs[i].axis_mm);
  EXPECT_LE(link.max_pending_seen, 4u);
  EXPECT_EQ(link.wait_markers, 1);
  EXPECT_EQ(loop.track().segments_queued, 50u);
  EXPECT_EQ(loop.track().reported_axis_mm, segs.back().axis_mm);
  EXPECT_EQ(loop.track().commanded_axis_mm, segs.back().axis_mm);
}

TEST(MotionLoop, StopHoldsAndFlushes) {
  FakeLink link;
  link.per_poll = 1;
  MotionLoop loop(link, control(4));
  const auto segs = segments(50);
  ASSERT_TRUE(loop.start(segs));
  double t = 0;
  for (int i = 0; i < 5; ++i) loop.tick(t += 0.002);
  loop.request_stop();
  for (int i = 0; i < 5; ++i) loop.tick(t += 0.002);
  EXPECT_TRUE(link.stop_seen);
  EXPECT_EQ(loop.state(), MotionLoopState::stopped);
  EXPECT_LT(link.received.size(), segs.size());
  const std::size_t sent = link.received.size();
  for (int i = 0; i < 5; ++i) loop.tick(t += 0.002);
  EXPECT_EQ(link.received.size(), sent);  // nothing more after a stop
  EXPECT_TRUE(loop.start(segs));          // a new run may start
}

TEST(MotionLoop, EmergencyStopLatchesUntilExplicitlyCleared) {
  FakeLink link;
  link.per_poll = 1;
  MotionLoop loop(link, control(4));
  const auto segs = segments(50);
  ASSERT_TRUE(loop.start(segs));
  double t = 0;
  loop.tick(t += 0.002);
  loop.request_emergency_stop();
  loop.tick(t += 0.002);
  EXPECT_EQ(loop.state(), MotionLoopState::fault);
  EXPECT_EQ(link.snapshot().fault, LinkFault::emergency_stop);
  for (int i = 0; i < 10; ++i) loop.tick(t += 0.002);
  EXPECT_EQ(loop.state(), MotionLoopState::fault);  // latched
  EXPECT_FALSE(loop.start(segs));
  loop.request_clear_fault();
  loop.tick(t += 0.002);
  EXPECT_EQ(loop.state(), MotionLoopState::idle);
  EXPECT_TRUE(loop.start(segs));
}

TEST(MotionLoop, LinkFaultEndsTheRunWithItsReason) {
  FakeLink link;
  link.per_poll = 1;
  MotionLoop loop(link, control(4));
  const auto segs = segments(50);
  ASSERT_TRUE(loop.start(segs));
  double t = 0;
  for (int i = 0; i < 5; ++i) loop.tick(t += 0.002);
  link.latch(LinkFault::alarm, "ALARM:1 (hard limit)");
  loop.tick(t += 0.002);
  EXPECT_EQ(loop.state(), MotionLoopState::fault);
  EXPECT_EQ(loop.error(), "ALARM:1 (hard limit)");
}

TEST(MotionLoop, RunMeasuresItsLoopAndReports) {
  FakeLink link;
  MotionLoop loop(link, control(8));
  const auto segs = segments(30);
  const runtime::MotionRunReport rep = runtime::run_motion(loop, segs, 10.0);
  EXPECT_TRUE(rep.completed) << rep.error;
  EXPECT_EQ(rep.state, MotionLoopState::done);
  EXPECT_GT(rep.loop.ticks, 10u);
  EXPECT_DOUBLE_EQ(rep.loop.rate_hz, 1000.0);
  EXPECT_EQ(rep.track.segments_queued, 30u);
}

TEST(MotionLoop, EmptyPathCompletesAtOnce) {
  FakeLink link;
  MotionLoop loop(link, control(8));
  const std::vector<CableSegment> none;
  const runtime::MotionRunReport rep = runtime::run_motion(loop, none, 5.0);
  EXPECT_TRUE(rep.completed);
  EXPECT_EQ(link.wait_markers, 1);
}

}  // namespace
}  // namespace cdpr::control
