// Shared set-up of the grbl link tests: a fast robot config (the simulated board runs in real
// time, so feeds and accelerations are high to keep the tests short), a simulated board on a
// real pty, a connected link, and trajectories planned by control/trajectory.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "cdpr/config/config.hpp"
#include "cdpr/control/motion_loop.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/control/trajectory.hpp"
#include "cdpr/io/grbl_link.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/motion_run.hpp"
#include "cdpr/sim/grbl_sim.hpp"

namespace cdpr::test {

inline const char* kFastConfig = R"(robot:
  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]
board:
  status_poll_rate_hz: 20
  response_timeout_s: 0.4
  max_rate_mm_min: [60000, 60000, 60000, 60000]
  acceleration_mm_s2: [20000, 20000, 20000, 20000]
control:
  loop_rate_hz: 500
  max_queued_lines: 16
motion:
  max_speed_mm_s: 400
  max_accel_mm_s2: 4000
  max_cable_speed_mm_s: 500
)";

inline Config fast_config() { return parse_config(kFastConfig, "fast.yaml"); }

inline RobotModel model_of(const Config& c) { return *RobotModel::create(c.robot, c.drives); }

/// Board options matching the config (settings preloaded), classic or grblHAL.
inline sim::GrblSimOptions sim_options(const Config& c, const RobotModel& m, bool classic) {
  SimBoardConfig sb;
  sb.classic = classic;
  return sim::grbl_sim_options(sb, &m, &c.board);
}

struct Rig {
  Config cfg;
  RobotModel model;
  std::unique_ptr<sim::GrblSim> sim;
  std::unique_ptr<io::GrblLink> link;
};

inline Rig make_rig(bool classic, double garbage_rate = 0.0) {
  Config cfg = fast_config();
  RobotModel model = model_of(cfg);
  sim::GrblSimOptions o = sim_options(cfg, model, classic);
  o.garbage_line_rate = garbage_rate;
  auto sim = sim::GrblSim::start(o);
  EXPECT_TRUE(sim.has_value());
  cfg.board.port = (*sim)->port_path();
  auto link = io::GrblLink::connect(cfg.board, cfg.control);
  EXPECT_TRUE(link.has_value()) << (link ? "" : link.error().message);
  return Rig{cfg, model, std::move(*sim), link ? std::move(*link) : nullptr};
}

inline control::Trajectory plan(const Rig& r, Result<control::Path> path) {
  EXPECT_TRUE(path.has_value());
  auto t = control::Trajectory::plan(r.model, r.cfg.motion, control::with_approach(r.model.home_mm(), *path));
  EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().message);
  return std::move(*t);
}

/// Calls f() on another thread once the board has planned `blocks` blocks.
inline std::thread after_blocks(sim::GrblSim& sim, std::uint64_t blocks, std::function<void()> f) {
  return std::thread([&sim, blocks, f = std::move(f)] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (sim.stats().blocks_planned < blocks && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    f();
  });
}

}  // namespace cdpr::test
