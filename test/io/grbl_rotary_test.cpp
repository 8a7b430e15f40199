// The scan's rotary axis on the grbl link against the simulated board with a fifth axis (B):
// the board reports it in its status, obeys the link's G1 on it, and the link's snapshot carries
// its angle; the cable axes stay where they were. A letter the board lacks or a cable uses is
// refused with one line.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "grbl_fixture.hpp"

namespace cdpr::test {
namespace {

// Polls the link until pred() or timeout; true if pred() held.
template <class Pred>
bool poll_until(io::GrblLink& link, double timeout_s, Pred pred) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    link.poll();
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

TEST(GrblRotary, FifthAxisTurnsAndIsReported) {
  Config cfg = fast_config();
  RobotModel model = model_of(cfg);
  sim::GrblSimOptions o = sim_options(cfg, model, false);
  o.axes = 5;
  o.settings.emplace_back(104, 100.0);    // steps/deg
  o.settings.emplace_back(114, 36000.0);  // deg/min
  o.settings.emplace_back(124, 3600.0);   // deg/s^2
  auto sim = sim::GrblSim::start(o);
  ASSERT_TRUE(sim.has_value());
  cfg.board.port = (*sim)->port_path();
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_TRUE(link.has_value()) << link.error().message;
  io::GrblLink& l = **link;

  EXPECT_FALSE(l.queue_rotary_move(10, 1000).has_value());  // none configured yet
  EXPECT_FALSE(l.set_rotary_axis('A').has_value());          // a cable's axis
  EXPECT_FALSE(l.set_rotary_axis('C').has_value());          // the board has 5 axes: XYZAB
  EXPECT_FALSE(l.set_rotary_axis('Q').has_value());          // no grbl axis
  ASSERT_TRUE(l.set_rotary_axis('B').has_value());
  ASSERT_TRUE(poll_until(l, 2.0, [&] { return l.snapshot().rotary_valid && l.snapshot().position_valid; }));
  const auto cables_before = l.snapshot().reported_axis_mm;

  for (const double angle : {90.0, 315.0, 45.0}) {
    ASSERT_TRUE(l.queue_rotary_move(angle, 36000).has_value());
    const bool there = poll_until(l, 10.0, [&] {
      const auto& s = l.snapshot();
      return l.drained() && !s.board_moving && std::abs(s.reported_rotary_deg - angle) < 0.011;
    });
    EXPECT_TRUE(there) << angle << " reported " << l.snapshot().reported_rotary_deg;
    EXPECT_NEAR((*sim)->position_mm()[4], angle, 0.011);
  }
  EXPECT_EQ(l.snapshot().reported_axis_mm, cables_before);
  EXPECT_EQ(l.snapshot().fault, control::LinkFault::none) << l.snapshot().fault_reason;
}

}  // namespace
}  // namespace cdpr::test
