// Streaming through the link to the simulated board on a real pty: a 100 mm circle and a 100 mm
// square end on the commanded cable lengths within one step, every line acknowledged exactly
// once, never more bytes in flight than the board's RX buffer holds (grblHAL and classic 127 B).
#include "grbl_fixture.hpp"

#include <cmath>

namespace cdpr::test {
namespace {

struct StreamCase {
  const char* name;
  bool classic;
  bool square;
  double garbage_rate;
};

class Stream : public ::testing::TestWithParam<StreamCase> {};

TEST_P(Stream, EndsOnCommandedLengthsWithEveryLineAcknowledged) {
  const StreamCase c = GetParam();
  Rig r = make_rig(c.classic, c.garbage_rate);
  ASSERT_NE(r.link, nullptr);
  EXPECT_EQ(r.link->info().rx_buffer_bytes, c.classic ? 127u : 1023u);
  const Eigen::Vector2d centre = r.model.home_mm();
  const control::Trajectory traj =
      c.square ? plan(r, control::make_square(centre, 100.0)) : plan(r, control::make_circle(centre, 50.0));
  ASSERT_GT(traj.segments().size(), 20u);

  const control::LinkStats before = r.link->snapshot().stats;  // start-up sent $I
  control::MotionLoop loop(*r.link, r.cfg.control);
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 60.0);
  ASSERT_TRUE(rep.completed) << rep.error;

  // Acknowledgements: every sent line answered by exactly one ok, none unmatched or lost.
  const control::LinkStats& s = rep.link;
  EXPECT_EQ(s.lines_sent, s.lines_queued);
  EXPECT_EQ(s.acks_ok, s.lines_sent);
  EXPECT_EQ(s.acks_error, 0u);
  EXPECT_EQ(s.unmatched_acks, 0u);
  EXPECT_EQ(s.discarded_lines, 0u);
  EXPECT_EQ(s.bytes_in_flight, 0u);
  EXPECT_EQ(s.lines_sent - before.lines_sent, traj.segments().size() + 2);  // + G21G90 preamble, G4P0
  // Flow control: peak in flight within the RX buffer, and the board never dropped a byte.
  EXPECT_LE(s.peak_bytes_in_flight, s.rx_buffer_bytes);
  EXPECT_GT(s.peak_bytes_in_flight, s.rx_buffer_bytes / 2);  // the buffer was actually used
  const sim::GrblSimStats b = r.sim->stats();
  EXPECT_EQ(b.rx_overflow_bytes, 0u);
  EXPECT_LE(b.peak_rx_used, b.rx_usable);
  EXPECT_EQ(b.oks, s.acks_ok);
  if (c.garbage_rate > 0) {
    EXPECT_GT(rep.link.garbled_lines, 0u);
  }

  // Position: the board's report and its step counters equal the commanded lengths within a step.
  ASSERT_TRUE(rep.track.reported_valid);
  const sim::SimSteps board_steps = r.sim->position_steps();
  const CableLengths commanded = r.model.lengths_for_steps(traj.end_steps());
  for (int i = 0; i < 4; ++i) {
    const double spm = r.model.steps_per_mm(i);
    const auto reported_steps = std::llround(rep.track.reported_axis_mm[static_cast<std::size_t>(i)] * spm);
    EXPECT_LE(std::llabs(reported_steps - traj.end_steps()[static_cast<std::size_t>(i)]), 1) << "axis " << i;
    EXPECT_LE(std::llabs(board_steps[static_cast<std::size_t>(i)] - traj.end_steps()[static_cast<std::size_t>(i)]), 1);
    const double reported_length = r.model.length_at_zero_steps_mm()[i] + rep.track.reported_axis_mm[static_cast<std::size_t>(i)];
    EXPECT_NEAR(reported_length, commanded[i], 1.0 / spm);
  }
  EXPECT_GT(rep.loop.ticks, 10u);
}

INSTANTIATE_TEST_SUITE_P(
    Boards, Stream,
    ::testing::Values(StreamCase{"grblhal_circle", false, false, 0.0}, StreamCase{"grblhal_square", false, true, 0.0},
                      StreamCase{"classic127_circle", true, false, 0.0}, StreamCase{"classic127_square", true, true, 0.0},
                      StreamCase{"grblhal_circle_noisy_line", false, false, 0.2}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

}  // namespace
}  // namespace cdpr::test
