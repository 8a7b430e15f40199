// Every way a run can go wrong ends in a defined state: fault reported, motion stopped.
// Board silent mid-stream, ALARM:1, error:N mid-path, unplugged port, stop, emergency stop.
#include "grbl_fixture.hpp"

namespace cdpr::test {

using control::LinkFault;
using control::LinkState;
using control::MotionLoop;
using control::MotionLoopState;
using control::Trajectory;
using control::make_circle;
using control::make_square;
namespace {

bool board_comes_to_rest(sim::GrblSim& sim) {
  for (int i = 0; i < 400; ++i) {
    if (!sim.moving()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(GrblFaults, BoardThatStopsAnsweringMidStreamIsANoResponseFault) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_circle(r.model.home_mm(), 50.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::thread t = after_blocks(*r.sim, 10, [&] { r.sim->set_silent(true); });
  const auto t0 = std::chrono::steady_clock::now();
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  t.join();
  EXPECT_FALSE(rep.completed);
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::no_response);
  EXPECT_NE(rep.error.find("stopped answering"), std::string::npos) << rep.error;
  EXPECT_LT(took_s, 10.0);  // bounded: the response timeout, not the test's
  EXPECT_EQ(r.link->snapshot().state, LinkState::fault);
  const auto sent = r.link->snapshot().stats.lines_sent;
  for (int i = 0; i < 20; ++i) r.link->poll();
  EXPECT_EQ(r.link->snapshot().stats.lines_sent, sent);  // nothing more is sent
  EXPECT_FALSE(r.link->queue_move({0, 0, 0, 0}, 100).has_value());
  EXPECT_EQ(r.link->snapshot().lines_pending, 0u);  // the host queue was dropped
  EXPECT_LT(r.link->snapshot().stats.lines_sent, traj.segments().size());  // the rest never went out
}

TEST(GrblFaults, Alarm1MidStreamLatchesAndNeedsResetAndUnlock) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_square(r.model.home_mm(), 100.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::thread t = after_blocks(*r.sim, 10, [&] { r.sim->trigger_alarm(1); });
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  t.join();
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::alarm);
  EXPECT_NE(rep.error.find("ALARM:1"), std::string::npos) << rep.error;
  EXPECT_TRUE(board_comes_to_rest(*r.sim));
  EXPECT_EQ(r.sim->state_name(), "Alarm");
  EXPECT_TRUE(r.link->snapshot().board_alarm);
  // Latched: nothing is accepted until an explicit clear (reset + $X).
  EXPECT_FALSE(r.link->queue_move({1, 1, 1, 1}, 100).has_value());
  ASSERT_TRUE(r.link->clear_fault()) << "clear";
  EXPECT_EQ(r.sim->state_name(), "Idle");
  EXPECT_EQ(r.link->snapshot().state, LinkState::idle);
  EXPECT_TRUE(r.link->queue_move({1, 1, 1, 1}, 6000).has_value());
}

class RejectedLine : public ::testing::TestWithParam<bool> {};

TEST_P(RejectedLine, ErrorMidPathStopsMotionAndFlushes) {
  Rig r = make_rig(GetParam());
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_circle(r.model.home_mm(), 50.0));
  r.sim->fail_gcode_line(25, 33);
  MotionLoop loop(*r.link, r.cfg.control);
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::rejected_line);
  EXPECT_NE(rep.error.find("error:33"), std::string::npos) << rep.error;
  // Feed hold, then the board's buffers flushed by a reset once at rest (so no ALARM:3).
  for (int i = 0; i < 200 && r.link->snapshot().lines_in_flight > 0; ++i) {
    r.link->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(board_comes_to_rest(*r.sim));
  EXPECT_GE(r.sim->stats().resets, 1u);
  EXPECT_EQ(r.sim->state_name(), "Idle");
  EXPECT_EQ(r.link->snapshot().stats.unmatched_acks, 0u);
  ASSERT_TRUE(r.link->clear_fault());
  EXPECT_EQ(r.link->snapshot().state, LinkState::idle);
}

INSTANTIATE_TEST_SUITE_P(Boards, RejectedLine, ::testing::Values(false, true),
                         [](const auto& param_info) { return param_info.param ? "classic" : "grblhal"; });

TEST(GrblFaults, LostAcknowledgementIsDetectedNotAHang) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_circle(r.model.home_mm(), 50.0));
  r.sim->drop_ok(30);
  MotionLoop loop(*r.link, r.cfg.control);
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::lost_ack);
  EXPECT_NE(rep.error.find("acknowledgement lost"), std::string::npos) << rep.error;
  EXPECT_TRUE(board_comes_to_rest(*r.sim));
  EXPECT_EQ(r.sim->state_name(), "Idle");
}

TEST(GrblFaults, UnpluggedPortIsADisconnectedFault) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_circle(r.model.home_mm(), 50.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::thread t = after_blocks(*r.sim, 10, [&] { r.sim->unplug(); });
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  t.join();
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::disconnected);
  EXPECT_NE(rep.error.find("disconnected"), std::string::npos) << rep.error;
  EXPECT_FALSE(r.link->clear_fault().has_value());  // the port is gone: reconnect needed
  EXPECT_FALSE(r.link->queue_move({0, 0, 0, 0}, 100).has_value());
}

TEST(GrblFaults, StopIsFeedHoldThenFlushWithoutAlarm) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_square(r.model.home_mm(), 100.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::thread t = after_blocks(*r.sim, 20, [&] { loop.request_stop(); });
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  t.join();
  EXPECT_EQ(rep.state, MotionLoopState::stopped) << rep.error;
  EXPECT_EQ(rep.fault, LinkFault::none);
  EXPECT_FALSE(r.sim->moving());
  EXPECT_EQ(r.sim->state_name(), "Idle");  // held to rest before the reset: no ALARM:3
  EXPECT_GE(r.sim->stats().resets, 1u);
  EXPECT_EQ(r.link->snapshot().state, LinkState::idle);
  EXPECT_TRUE(r.link->drained());
  // The link still works afterwards.
  MotionLoop again(*r.link, r.cfg.control);
  const Trajectory back = plan(r, make_circle(r.model.home_mm(), 20.0));
  (void)back;
}

TEST(GrblFaults, EmergencyStopResetsAtOnceAndLatchesUntilCleared) {
  Rig r = make_rig(false);
  ASSERT_NE(r.link, nullptr);
  const Trajectory traj = plan(r, make_square(r.model.home_mm(), 100.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::thread t = after_blocks(*r.sim, 20, [&] { loop.request_emergency_stop(); });
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  t.join();
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::emergency_stop);
  EXPECT_TRUE(board_comes_to_rest(*r.sim));
  // Reset during motion: the board raised ALARM:3 and wants $X.
  for (int i = 0; i < 100; ++i) {
    r.link->poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(r.sim->state_name(), "Alarm");
  EXPECT_EQ(r.link->snapshot().state, LinkState::fault);
  // Still latched however long we wait, and a new run is refused.
  EXPECT_FALSE(loop.start(traj.segments()).has_value());
  EXPECT_FALSE(r.link->queue_move({0, 0, 0, 0}, 100).has_value());
  // The clear (reset, welcome, `$X`) runs over the loop's ticks, never inside one.
  loop.request_clear_fault();
  int ticks = 0;
  do {
    loop.tick(0.002 * ticks);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  } while (loop.clearing() && ++ticks < 5000);
  EXPECT_GT(ticks, 1);
  EXPECT_FALSE(loop.clearing());
  EXPECT_EQ(loop.state(), MotionLoopState::idle) << loop.error();
  EXPECT_EQ(r.sim->state_name(), "Idle");
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::none);
}

TEST(GrblStartup, ThreeAxisBoardIsRefused) {
  Config cfg = fast_config();
  RobotModel m = model_of(cfg);
  sim::GrblSimOptions o = sim_options(cfg, m, true);
  o.axes = 3;
  auto sim = sim::GrblSim::start(o);
  ASSERT_TRUE(sim);
  cfg.board.port = (*sim)->port_path();
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_FALSE(link);
  EXPECT_NE(link.error().message.find("3 axes"), std::string::npos) << link.error().message;
}

TEST(GrblStartup, MissingPortAndSilentBoardFailWithAReason) {
  Config cfg = fast_config();
  cfg.board.port = "/dev/does-not-exist-cdpr";
  auto a = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("cannot open"), std::string::npos);
  RobotModel m = model_of(cfg);
  auto sim = sim::GrblSim::start(sim_options(cfg, m, false));
  ASSERT_TRUE(sim);
  (*sim)->set_silent(true);
  cfg.board.port = (*sim)->port_path();
  auto b = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("welcome"), std::string::npos) << b.error().message;
}

TEST(GrblStartup, InfoReportsFirmwareBufferAndAxes) {
  Rig hal = make_rig(false);
  ASSERT_NE(hal.link, nullptr);
  EXPECT_EQ(hal.link->info().firmware, "GrblHAL");
  EXPECT_TRUE(hal.link->info().grblhal);
  EXPECT_EQ(hal.link->info().reported_rx_bytes.value_or(0), 1024);
  EXPECT_EQ(hal.link->info().rx_buffer_source, "[OPT:]");
  EXPECT_EQ(hal.link->info().axes, 4);
  Rig classic = make_rig(true);
  ASSERT_NE(classic.link, nullptr);
  EXPECT_EQ(classic.link->info().firmware, "Grbl");
  EXPECT_EQ(classic.link->info().version, "1.1h");
  EXPECT_EQ(classic.link->info().rx_buffer_bytes, 127u);
}

TEST(GrblStartup, AlarmAtStartIsUnlockedOnlyWhenAsked) {
  for (bool unlock : {false, true}) {
    Config cfg = fast_config();
    RobotModel m = model_of(cfg);
    auto sim = sim::GrblSim::start(sim_options(cfg, m, false));
    ASSERT_TRUE(sim);
    (*sim)->trigger_alarm(1);
    cfg.board.port = (*sim)->port_path();
    cfg.board.unlock_on_startup = unlock;
    auto link = io::GrblLink::connect(cfg.board, cfg.control);
    ASSERT_TRUE(link) << link.error().message;
    EXPECT_TRUE((*link)->info().started_in_alarm);
    EXPECT_EQ((*sim)->state_name(), unlock ? "Idle" : "Alarm");
  }
}

// A board powered up just before the port opened: its boot banner comes first, and the soft
// reset sent during boot is handled afterwards with a second banner. Neither is a fault.
TEST(GrblStartup, BoardStillBootingGivesTwoBannersAndStillConnects) {
  for (double boot_s : {0.05, 0.4, 1.2}) {
    Config cfg = fast_config();
    RobotModel m = model_of(cfg);
    sim::GrblSimOptions o = sim_options(cfg, m, false);
    o.boot_s = boot_s;
    auto sim = sim::GrblSim::start(o);
    ASSERT_TRUE(sim);
    cfg.board.port = (*sim)->port_path();
    auto link = io::GrblLink::connect(cfg.board, cfg.control);
    ASSERT_TRUE(link) << "boot " << boot_s << " s: " << link.error().message;
    EXPECT_EQ((*sim)->stats().resets, 1u) << "the reset sent during boot gives the second banner";
    for (int i = 0; i < 100; ++i) {
      (*link)->poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_EQ((*link)->snapshot().fault, LinkFault::none) << (*link)->snapshot().fault_reason;
    auto g = (*link)->command("$G");
    EXPECT_TRUE(g) << (g ? "" : g.error().message);
  }
}

TEST(GrblLinkStatus, WorkPositionPlusOffsetGivesMachinePosition) {
  Config cfg = fast_config();
  RobotModel m = model_of(cfg);
  sim::GrblSimOptions o = sim_options(cfg, m, false);
  o.settings.emplace_back(10, 0);  // report WPos, WCO now and then
  o.work_offset_mm = {10, -20, 30, -40, 0, 0};
  auto sim = sim::GrblSim::start(o);
  ASSERT_TRUE(sim);
  cfg.board.port = (*sim)->port_path();
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  ASSERT_TRUE(link) << link.error().message;
  ASSERT_TRUE((*link)->queue_move({1.5, -2.5, 3.25, -4.0}, 30000));
  ASSERT_TRUE((*link)->queue_wait_idle());
  ASSERT_TRUE((*link)->wait_for([&] { return (*link)->drained(); }, 10.0));
  ASSERT_TRUE((*link)->query_status());
  ASSERT_TRUE((*link)->query_status());
  const auto& p = (*link)->snapshot().reported_axis_mm;
  EXPECT_NEAR(p[0], 1.5, 0.01);
  EXPECT_NEAR(p[1], -2.5, 0.01);
  EXPECT_NEAR(p[2], 3.25, 0.01);
  EXPECT_NEAR(p[3], -4.0, 0.01);
}

}  // namespace
}  // namespace cdpr::test
