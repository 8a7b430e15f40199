// LinkProxy / LinkService: requests reach the real link in order, the proxy's view is
// conservative until the link thread has caught up, a clear is answered without either side
// waiting (clear_fault() is the blocking form).
#include "cdpr/runtime/link_proxy.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <optional>
#include <thread>
#include <vector>

namespace cdpr::runtime {
namespace {

// A link that executes moves at once when told to (drain()).
class FakeLink final : public control::MotionLink {
 public:
  void poll() override {
    ++polls;
    // A clear that takes clear_polls link steps (a real board's reset, welcome and unlock).
    if (clear_left > 0 && --clear_left == 0) clear_outcome_ = clear_now();
  }
  Result<void> queue_move(const std::array<double, 4>& axis_mm, double) override {
    if (snap_.fault != control::LinkFault::none) return fail("faulted");
    moves.push_back(axis_mm[0]);
    ++snap_.lines_pending;
    snap_.state = control::LinkState::running;
    return {};
  }
  Result<void> queue_wait_idle() override {
    ++waits;
    return {};
  }
  std::size_t queue_space() const override { return 8 - std::min<std::size_t>(8, snap_.lines_pending); }
  bool drained() const override { return snap_.lines_pending == 0; }
  void feed_hold() override { ++holds; }
  void resume() override { ++resumes; }
  void stop() override {
    ++stops;
    snap_.lines_pending = 0;
    snap_.state = control::LinkState::idle;
  }
  void emergency_stop() override {
    snap_.fault = control::LinkFault::emergency_stop;
    snap_.fault_reason = "emergency stop requested by the host";
    snap_.state = control::LinkState::fault;
  }
  Result<void> clear_fault() override {
    if (clear_polls == 0) return clear_now();
    begin_clear_fault();  // the blocking form: poll until it has ended
    while (clear_left > 0) poll();
    return *take_clear_outcome();
  }
  void begin_clear_fault() override {
    if (clear_polls == 0) {
      clear_outcome_ = clear_now();
      return;
    }
    clear_left = clear_polls;
  }
  Result<void> clear_now() {
    if (!clear_works) return fail("board still in alarm");
    snap_.fault = control::LinkFault::none;
    snap_.fault_reason.clear();
    snap_.state = control::LinkState::idle;
    return {};
  }
  const control::LinkSnapshot& snapshot() const override { return snap_; }
  FakeLink() { snap_.state = control::LinkState::idle; }
  void drain() {
    snap_.lines_pending = 0;
    snap_.state = control::LinkState::idle;
  }

  std::vector<double> moves;
  int waits = 0, holds = 0, resumes = 0, stops = 0, polls = 0;
  bool clear_works = true;
  int clear_polls = 0;  ///< link steps a clear takes (0: ends at once)
  int clear_left = 0;
  control::LinkSnapshot snap_;
};

TEST(LinkProxy, MovesArriveInOrderAndCountAsPendingUntilExecuted) {
  LinkChannel ch;
  FakeLink real;
  LinkService service(ch, real);
  service.service_once();
  LinkProxy proxy(ch, 1.0);
  proxy.poll();
  EXPECT_TRUE(proxy.drained());
  const std::size_t space = proxy.queue_space();
  ASSERT_EQ(space, 8u);
  ASSERT_TRUE(proxy.queue_move({1, 0, 0, 0}, 100));
  ASSERT_TRUE(proxy.queue_move({2, 0, 0, 0}, 100));
  ASSERT_TRUE(proxy.queue_wait_idle());
  // Not executed yet: pending, less space, not drained, not idle.
  EXPECT_FALSE(proxy.drained());
  EXPECT_EQ(proxy.snapshot().lines_pending, 3u);
  EXPECT_EQ(proxy.queue_space(), space - 3);
  EXPECT_EQ(proxy.snapshot().state, control::LinkState::running);
  EXPECT_EQ(service.service_once(), 3);
  EXPECT_EQ(real.moves, (std::vector<double>{1, 2}));
  EXPECT_EQ(real.waits, 1);
  proxy.poll();
  EXPECT_FALSE(proxy.drained());  // the real link still has them
  real.drain();
  service.service_once();
  proxy.poll();
  EXPECT_TRUE(proxy.drained());
  EXPECT_EQ(proxy.snapshot().state, control::LinkState::idle);
}

TEST(LinkProxy, StopAndEmergencyStopShowAtOnce) {
  LinkChannel ch;
  FakeLink real;
  LinkService service(ch, real);
  service.service_once();
  LinkProxy proxy(ch, 1.0);
  proxy.poll();
  proxy.stop();
  EXPECT_TRUE(proxy.snapshot().stop_in_progress);
  EXPECT_FALSE(proxy.queue_move({1, 0, 0, 0}, 100));  // nothing new while a stop is pending
  service.service_once();
  proxy.poll();
  EXPECT_EQ(real.stops, 1);
  EXPECT_FALSE(proxy.snapshot().stop_in_progress);
  ASSERT_TRUE(proxy.queue_move({1, 0, 0, 0}, 100));

  proxy.emergency_stop();
  EXPECT_EQ(proxy.snapshot().fault, control::LinkFault::emergency_stop);
  EXPECT_FALSE(proxy.queue_move({2, 0, 0, 0}, 100));
  service.service_once();
  proxy.poll();
  EXPECT_EQ(proxy.snapshot().fault, control::LinkFault::emergency_stop);
  EXPECT_EQ(proxy.snapshot().fault_reason, "emergency stop requested by the host");
}

TEST(LinkProxy, ClearFaultWaitsForTheLinkThreadsAnswer) {
  LinkChannel ch;
  FakeLink real;
  LinkService service(ch, real);
  real.emergency_stop();
  service.service_once();
  LinkProxy proxy(ch, 2.0);
  proxy.poll();
  ASSERT_EQ(proxy.snapshot().fault, control::LinkFault::emergency_stop);
  std::atomic<bool> stop{false};
  std::thread link_thread([&] {
    while (!stop.load()) {
      service.service_once();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  real.clear_works = false;
  auto refused = proxy.clear_fault();
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message, "board still in alarm");
  stop.store(true);
  link_thread.join();
  real.clear_works = true;
  stop.store(false);
  std::thread link_thread2([&] {
    while (!stop.load()) {
      service.service_once();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  EXPECT_TRUE(proxy.clear_fault());
  proxy.poll();
  EXPECT_EQ(proxy.snapshot().fault, control::LinkFault::none);
  stop.store(true);
  link_thread2.join();
}

// A board's clear takes many link steps: each service round polls the link once and returns
// (the link thread keeps its 1 ms period), the requests made after the clear wait until it has
// ended, and the proxy answers on a later control tick, showing the fault until then.
TEST(LinkProxy, AClearTakingManyLinkStepsBlocksNeitherThread) {
  LinkChannel ch;
  FakeLink real;
  real.clear_polls = 5;
  LinkService service(ch, real);
  real.emergency_stop();
  service.service_once();
  LinkProxy proxy(ch, 10.0);
  proxy.poll();
  proxy.begin_clear_fault();
  proxy.feed_hold();  // made after the clear: executed after it
  EXPECT_FALSE(proxy.take_clear_outcome().has_value());
  std::optional<Result<void>> outcome;
  int rounds = 0;
  while (!outcome && rounds < 50) {
    const int polls_before = real.polls;
    service.service_once();
    ++rounds;
    EXPECT_EQ(real.polls - polls_before, 1) << "round " << rounds;  // one step, not the whole clear
    EXPECT_EQ(real.holds, 0) << "round " << rounds;
    proxy.poll();
    outcome = proxy.take_clear_outcome();
    if (!outcome) {
      EXPECT_EQ(proxy.snapshot().fault, control::LinkFault::emergency_stop) << "round " << rounds;
    }
  }
  ASSERT_TRUE(outcome.has_value());
  EXPECT_TRUE(outcome->has_value());
  EXPECT_EQ(rounds, 5);
  EXPECT_EQ(proxy.snapshot().fault, control::LinkFault::none);
  EXPECT_FALSE(proxy.take_clear_outcome().has_value());  // handed over once
  service.service_once();
  EXPECT_EQ(real.holds, 1);
}

// The proxy's deadline for the answer is kept without waiting: until it passes there is no
// outcome, then the clear is refused as unanswered (and a late answer is not taken for it).
TEST(LinkProxy, AClearUnansweredPastItsDeadlineIsRefusedWithoutWaiting) {
  LinkChannel ch;
  LinkProxy proxy(ch, 0.05);
  proxy.begin_clear_fault();
  int ticks = 0;
  std::optional<Result<void>> outcome;
  const auto start = std::chrono::steady_clock::now();
  while (!outcome && std::chrono::steady_clock::now() - start < std::chrono::seconds(5)) {
    proxy.poll();
    outcome = proxy.take_clear_outcome();
    ++ticks;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(outcome.has_value());
  ASSERT_FALSE(outcome->has_value());
  EXPECT_NE(outcome->error().message.find("did not answer"), std::string::npos);
  EXPECT_GT(ticks, 1);  // each call returned at once while the deadline had not passed
}

TEST(LinkProxy, ClearFaultTimesOutWhenTheLinkThreadIsGone) {
  LinkChannel ch;
  LinkProxy proxy(ch, 0.05);
  auto r = proxy.clear_fault();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("did not answer"), std::string::npos);
}

TEST(LinkProxy, ManyMovesAcrossThreadsArriveInOrder) {
  LinkChannel ch(64);
  FakeLink real;
  LinkService service(ch, real);
  service.service_once();
  std::atomic<bool> stop{false};
  std::thread link_thread([&] {
    while (!stop.load(std::memory_order_relaxed)) {
      service.service_once();
      real.drain();  // the board executes everything at once
    }
    service.service_once();
  });
  LinkProxy proxy(ch, 1.0);
  constexpr int kMoves = 100000;
  int sent = 0;
  while (sent < kMoves) {
    proxy.poll();
    if (proxy.queue_space() > 0 && proxy.queue_move({static_cast<double>(sent), 0, 0, 0}, 100)) ++sent;
  }
  while (!proxy.drained()) proxy.poll();
  stop.store(true);
  link_thread.join();
  ASSERT_EQ(real.moves.size(), static_cast<std::size_t>(kMoves));
  for (int i = 0; i < kMoves; ++i) ASSERT_EQ(real.moves[static_cast<std::size_t>(i)], i);
}

}  // namespace
}  // namespace cdpr::runtime
