// A board whose port vanished and came back (GrblLink::reopen): with its position kept it is
// found unreset and its position is the one it had; after a power cycle the reset is found (its
// banner, or alarm at position 0); a board still running its buffered lines is stopped without
// an alarm; a port that is missing, answers garbage or came back with other settings is a
// one-line failure with the port closed again, never a hang.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "cdpr/sim/pty.hpp"
#include "grbl_fixture.hpp"

namespace cdpr::test {
namespace {

using control::LinkFault;
using control::MotionLoop;
using control::MotionLoopState;

struct ReopenRig {
  Config cfg;
  RobotModel model;
  std::unique_ptr<sim::GrblSim> sim;
  std::unique_ptr<io::GrblLink> link;
};

// The board behind a stable name (a symlink, like /dev/serial/by-id/...), settings remembered.
ReopenRig make_reopen_rig(const std::string& name, std::vector<std::pair<int, double>> extra = {}) {
  Config cfg = fast_config();
  RobotModel model = model_of(cfg);
  sim::GrblSimOptions o = sim_options(cfg, model, false);
  o.link_path = testing::TempDir() + "/" + name + "_" + std::to_string(::getpid());
  for (const auto& s : extra) o.settings.push_back(s);
  auto sim = sim::GrblSim::start(o);
  EXPECT_TRUE(sim.has_value());
  cfg.board.port = o.link_path;
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  EXPECT_TRUE(link.has_value()) << (link ? "" : link.error().message);
  if (link) {
    EXPECT_TRUE((*link)->remember_settings().has_value());
  }
  return ReopenRig{cfg, model, std::move(*sim), link ? std::move(*link) : nullptr};
}

void move_to(io::GrblLink& link, const std::array<double, kCables>& axis_mm) {
  ASSERT_TRUE(link.queue_move(axis_mm, 6000).has_value());
  ASSERT_TRUE(link.queue_wait_idle().has_value());
  ASSERT_TRUE(link.wait_for([&] { return link.drained(); }, 10).has_value());
  ASSERT_TRUE(link.query_status().has_value());
}

void lose(ReopenRig& r) {
  r.sim->unplug();
  (void)r.link->wait_for([&] { return false; }, 1.0);  // polls until the fault
  ASSERT_EQ(r.link->snapshot().fault, LinkFault::disconnected);
  ASSERT_FALSE(r.link->snapshot().port_open);
}

TEST(GrblReopen, UnpluggedAtRestComesBackWithItsPosition) {
  ReopenRig r = make_reopen_rig("at_rest");
  ASSERT_NE(r.link, nullptr);
  move_to(*r.link, {12.5, -8.25, 3.0, 20.0});
  const auto before = r.link->snapshot().reported_axis_mm;
  lose(r);
  // Gone: reopening fails with the reason and leaves everything closed.
  auto missing = r.link->reopen();
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find(r.cfg.board.port), std::string::npos) << missing.error().message;
  EXPECT_FALSE(r.link->snapshot().port_open);
  EXPECT_FALSE(r.link->clear_fault().has_value());

  ASSERT_TRUE(r.sim->replug(false).has_value());
  const auto t0 = std::chrono::steady_clock::now();
  auto back = r.link->reopen();
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ measured ] reopen of a board at rest: %.3f s (0.3 s of it waiting for banners)\n", took_s);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_FALSE(back->board_reset) << back->evidence;
  EXPECT_EQ(r.link->snapshot().reopens, 1u);
  EXPECT_FALSE(r.link->snapshot().board_was_reset);
  for (int i = 0; i < kCables; ++i) EXPECT_DOUBLE_EQ(r.link->snapshot().reported_axis_mm[i], before[i]);
  // The loss stays latched: nothing moves until the fault is cleared.
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::disconnected);
  EXPECT_FALSE(r.link->queue_move({0, 0, 0, 0}, 1000).has_value());
  ASSERT_TRUE(r.link->clear_fault().has_value());
  move_to(*r.link, {0, 0, 0, 0});
  EXPECT_EQ(r.sim->position_steps()[0], 0);
}

TEST(GrblReopen, PowerCycledBoardIsFoundResetByItsBanner) {
  ReopenRig r = make_reopen_rig("power_cycled");
  ASSERT_NE(r.link, nullptr);
  move_to(*r.link, {12.5, -8.25, 3.0, 20.0});
  lose(r);
  ASSERT_TRUE(r.sim->replug(true).has_value());
  auto back = r.link->reopen();
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_TRUE(back->board_reset);
  EXPECT_NE(back->evidence.find("banner"), std::string::npos) << back->evidence;
  EXPECT_TRUE(r.link->snapshot().board_was_reset);
  EXPECT_DOUBLE_EQ(r.link->snapshot().reported_axis_mm[0], 0.0);
}

TEST(GrblReopen, ResetBoardWhoseBannerWasMissedIsFoundByAlarmAtZero) {
  ReopenRig r = make_reopen_rig("alarm_zero", {{22, 1}});  // homing enabled: boots in alarm
  ASSERT_NE(r.link, nullptr);
  move_to(*r.link, {12.5, -8.25, 3.0, 20.0});
  lose(r);
  ASSERT_TRUE(r.sim->replug(true).has_value());
  {
    // The banner went out before the host opened the port (read away here).
    auto peek = io::SerialPort::open(r.cfg.board.port, r.cfg.board.baud);
    ASSERT_TRUE(peek.has_value()) << peek.error().message;
    std::array<char, 256> buf;
    std::string got;
    for (int i = 0; i < 20; ++i) {
      auto n = peek->read_some(buf, 0.02);
      if (n) got.append(buf.data(), *n);
    }
    EXPECT_NE(got.find("Grbl"), std::string::npos) << got;  // it was there to be missed
  }
  auto back = r.link->reopen();
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_TRUE(back->board_reset);
  EXPECT_NE(back->evidence.find("alarm at position 0"), std::string::npos) << back->evidence;
}

TEST(GrblReopen, UnpluggedMidPathBoardIsStoppedWithoutAlarmAndKeepsItsPosition) {
  ReopenRig r = make_reopen_rig("mid_path");
  ASSERT_NE(r.link, nullptr);
  // Slow, and the board's buffers full: it runs on for about a second after the unplug.
  r.cfg.control.stream_lead_s = 0;
  r.cfg.motion.max_speed_mm_s = 100;
  const control::Trajectory traj = plan(Rig{r.cfg, r.model, nullptr, nullptr}, control::make_circle(r.model.home_mm(), 80.0));
  MotionLoop loop(*r.link, r.cfg.control);
  std::atomic<bool> replugged{false};
  std::thread t = after_blocks(*r.sim, 60, [&] {
    r.sim->unplug();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    replugged = r.sim->replug(false).has_value();
  });
  const runtime::MotionRunReport rep = runtime::run_motion(loop, traj.segments(), 30.0);
  t.join();
  ASSERT_TRUE(replugged.load());
  EXPECT_EQ(rep.state, MotionLoopState::fault);
  EXPECT_EQ(rep.fault, LinkFault::disconnected);
  auto back = r.link->reopen();
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_FALSE(back->board_reset) << back->evidence;
  EXPECT_TRUE(back->stopped_motion);
  EXPECT_FALSE(r.sim->moving());
  EXPECT_EQ(r.sim->state_name(), "Idle");  // held to rest before any reset: no ALARM:3
  const sim::SimAxes truth = r.sim->position_mm();
  for (int i = 0; i < kCables; ++i) EXPECT_NEAR(r.link->snapshot().reported_axis_mm[i], truth[i], 1e-3);
}

// The daemon restarted moments after a crash: the board still runs the lines it was sent. A
// reset in motion would be ALARM:3 and a lost position; start-up holds it to rest first.
TEST(GrblReopen, ConnectingToABoardStillRunningItsLinesHoldsItBeforeTheReset) {
  ReopenRig r = make_reopen_rig("still_running");
  ASSERT_NE(r.link, nullptr);
  ASSERT_TRUE(r.link->queue_move({20, -20, 20, -20}, 600).has_value());  // about 3 s at 10 mm/min
  ASSERT_TRUE(r.link->wait_for([&] { return std::abs(r.sim->position_mm()[0]) > 1.0; }, 3.0).has_value());
  r.link.reset();  // the daemon is gone; the board runs on
  ASSERT_TRUE(r.sim->moving());
  auto link = io::GrblLink::connect(r.cfg.board, r.cfg.control);
  ASSERT_TRUE(link.has_value()) << link.error().message;
  EXPECT_TRUE((*link)->info().held_motion_on_startup);
  EXPECT_FALSE((*link)->info().reset_in_motion_on_startup);
  EXPECT_FALSE((*link)->info().started_in_alarm);
  EXPECT_FALSE(r.sim->moving());
  EXPECT_EQ(r.sim->state_name(), "Idle");  // no ALARM:3
  ASSERT_TRUE((*link)->query_status().has_value());
  const sim::SimAxes truth = r.sim->position_mm();
  EXPECT_GT(std::abs(truth[0]), 1.0) << "it had moved before the hold";
  EXPECT_LT(std::abs(truth[0]), 19.9) << "and was stopped before the end of its line";
  for (int i = 0; i < kCables; ++i) EXPECT_NEAR((*link)->snapshot().reported_axis_mm[i], truth[i], 1e-3);
}

// At rest nothing is held: the start-up is the plain one.
TEST(GrblReopen, ConnectingToABoardAtRestHoldsNothing) {
  ReopenRig r = make_reopen_rig("at_rest_start");
  ASSERT_NE(r.link, nullptr);
  EXPECT_FALSE(r.link->info().held_motion_on_startup);
  EXPECT_FALSE(r.link->info().reset_in_motion_on_startup);
}

TEST(GrblReopen, GarbageOnTheReturningPortIsAFailureNotAHang) {
  ReopenRig r = make_reopen_rig("garbage");
  ASSERT_NE(r.link, nullptr);
  lose(r);
  // Something else appears under the board's name and sends noise.
  auto pty = sim::Pty::open();
  ASSERT_TRUE(pty.has_value());
  ASSERT_EQ(::symlink(pty->slave_path().c_str(), r.cfg.board.port.c_str()), 0);
  std::atomic<bool> quit{false};
  std::thread noise([&] {
    const char junk[] = "\xff\xfe#%&*^@ Grbl? <Idle|MPos:1,2> ok\x01\r\n";
    while (!quit.load()) {
      (void)::write(pty->master_fd(), junk, sizeof junk - 1);
      char sink[256];
      (void)::read(pty->master_fd(), sink, sizeof sink);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  auto back = r.link->reopen();
  quit = true;
  noise.join();
  ::unlink(r.cfg.board.port.c_str());
  ASSERT_FALSE(back.has_value());
  EXPECT_NE(back.error().message.find("no status report"), std::string::npos) << back.error().message;
  EXPECT_FALSE(r.link->snapshot().port_open);
  EXPECT_EQ(r.link->snapshot().fault, LinkFault::disconnected);
  EXPECT_EQ(r.link->snapshot().reopens, 0u);
}

TEST(GrblReopen, BoardBackWithOtherStepsPerMmIsRefused) {
  ReopenRig r = make_reopen_rig("settings");
  ASSERT_NE(r.link, nullptr);
  lose(r);
  ASSERT_TRUE(r.sim->replug(false).has_value());
  ASSERT_TRUE(r.link->reopen().has_value());
  ASSERT_TRUE(r.link->clear_fault().has_value());
  ASSERT_TRUE(r.link->command("$100=80").has_value());  // someone changed it meanwhile
  lose(r);
  ASSERT_TRUE(r.sim->replug(false).has_value());
  auto back = r.link->reopen();
  ASSERT_FALSE(back.has_value());
  EXPECT_NE(back.error().message.find("settings changed: $100"), std::string::npos) << back.error().message;
  EXPECT_FALSE(r.link->snapshot().port_open);
}

}  // namespace
}  // namespace cdpr::test
