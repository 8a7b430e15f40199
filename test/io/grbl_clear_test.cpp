// Clearing a fault without blocking (GrblLink::begin_clear_fault()): the clear is advanced by
// poll(), one step per call, so a loop with a deadline (the daemon's 1 ms link thread) keeps it.
// The evidence is the step count: a clear that waited inside a call would end in that call.
#include "grbl_fixture.hpp"

namespace cdpr::test {

using control::LinkFault;
using control::LinkState;

namespace {

struct ClearSteps {
  std::optional<Result<void>> outcome;
  int polls = 0;
  bool fault_shown_throughout = true;  ///< every snapshot while it ran showed the fault cleared
};

// Polls (1 ms apart, as a link thread would) until the clear begun has an outcome.
ClearSteps run_clear(io::GrblLink& link, LinkFault cleared) {
  ClearSteps s;
  while (!s.outcome && s.polls < 20000) {
    link.poll();
    ++s.polls;
    s.outcome = link.take_clear_outcome();
    if (!s.outcome) {
      s.fault_shown_throughout = s.fault_shown_throughout && link.clearing() &&
                                 link.snapshot().fault == cleared && link.snapshot().state == LinkState::fault;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return s;
}

bool wait_for_fault(io::GrblLink& link, LinkFault f) {
  for (int i = 0; i < 2000 && link.snapshot().fault != f; ++i) {
    link.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return link.snapshot().fault == f;
}

}  // namespace

// An alarm's clear is reset -> welcome, `?` -> status, `$X` -> ok, `?` -> status: each answer
// can only be read by a later poll() than the one that sent its question, so the clear takes at
// least four steps beyond begin_clear_fault().
TEST(GrblClear, AlarmClearIsAdvancedOneStepPerPollAndShowsTheFaultUntilItEnds) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  r.sim->trigger_alarm(1);
  ASSERT_TRUE(wait_for_fault(*r.link, LinkFault::alarm));
  const auto resets_before = r.sim->stats().resets;
  r.link->begin_clear_fault();
  EXPECT_TRUE(r.link->clearing());
  EXPECT_FALSE(r.link->take_clear_outcome().has_value());
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::alarm);
  const ClearSteps s = run_clear(*r.link, LinkFault::alarm);
  ASSERT_TRUE(s.outcome.has_value());
  ASSERT_TRUE(s.outcome->has_value()) << s.outcome->error().message;
  EXPECT_GE(s.polls, 4);
  EXPECT_TRUE(s.fault_shown_throughout);
  EXPECT_FALSE(r.link->clearing());
  EXPECT_GT(r.sim->stats().resets, resets_before);
  EXPECT_EQ(r.sim->state_name(), "Idle");  // unlocked
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::none);
  EXPECT_EQ(r.link->snapshot().state, LinkState::idle);
  EXPECT_TRUE(r.link->queue_move({1, 1, 1, 1}, 6000).has_value());
}

// A board in alarm that falls silent never sends the reset's welcome: the clear fails at its
// deadline (the response timeout) with the blocking clear's reason, every poll() meanwhile having
// returned (hundreds of 1 ms steps for a 0.4 s timeout, not one call that waited).
TEST(GrblClear, ClearOfABoardFallenSilentFailsAtItsDeadlineWithoutBlockingAPoll) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  r.sim->trigger_alarm(1);
  ASSERT_TRUE(wait_for_fault(*r.link, LinkFault::alarm));
  r.sim->set_silent(true);
  r.link->begin_clear_fault();
  const ClearSteps s = run_clear(*r.link, LinkFault::alarm);
  ASSERT_TRUE(s.outcome.has_value());
  ASSERT_FALSE(s.outcome->has_value());
  EXPECT_NE(s.outcome->error().message.find("board did not come back after reset"), std::string::npos)
      << s.outcome->error().message;
  EXPECT_GE(s.polls, 10);
  EXPECT_TRUE(s.fault_shown_throughout);
  EXPECT_NE(r.link->snapshot().fault, LinkFault::none);  // still latched
  // The board answers again; it dropped the reset while silent. The next clear sends its own
  // (it used to wait for the lost reset's welcome, and every clear failed until a reconnect).
  r.sim->set_silent(false);
  r.link->begin_clear_fault();
  const ClearSteps again = run_clear(*r.link, r.link->snapshot().fault);
  ASSERT_TRUE(again.outcome.has_value());
  EXPECT_TRUE(again.outcome->has_value()) << again.outcome->error().message;
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::none);
}

// The port gone: the outcome is there at once (nothing to wait for), with the blocking reason.
TEST(GrblClear, ClearWithThePortGoneEndsAtOnce) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  r.sim->unplug();
  ASSERT_TRUE(wait_for_fault(*r.link, LinkFault::disconnected));
  r.link->begin_clear_fault();
  auto outcome = r.link->take_clear_outcome();
  ASSERT_TRUE(outcome.has_value());
  ASSERT_FALSE(outcome->has_value());
  EXPECT_NE(outcome->error().message.find("the port is gone"), std::string::npos) << outcome->error().message;
  EXPECT_FALSE(r.link->clearing());
}

}  // namespace cdpr::test
