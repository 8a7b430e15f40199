// A simulated four-axis grbl board on a pseudo-terminal, in real time: what the host link and
// `cdpr board` are tested against, and what `cdpr sim controller` serves.
//
// Behaves like grbl 1.1h (classic: 128-byte RX ring = 127 usable, 15 planner blocks) or grblHAL
// (larger RX buffer reported in [OPT:], 35 blocks, sticky errors, $376 rotary-axis mask):
// welcome line on reset, `$I`, `$$`, `$N=V`, `$X`, `$G`, `$J=` jogs, `ok`/`error:N`, G90/G91 G0/G1
// G4 (G4 waits for the planner to empty), status reports (MPos or WPos+WCO per $10, Bf, FS),
// real-time `?` `!` `~` 0x18 0x85, `$` commands refused with error:8 while moving, reset during
// motion -> ALARM:3, targets rounded to whole steps, acceleration- and rate-limited motion
// ($110-$113, $120-$123). The RX buffer is bounded: bytes beyond it are dropped and counted, so a
// host that overfills it is caught. Fault injection for tests: alarm, silence, unplug, error:N.
//
// Threads: the board runs its own thread; every public method is safe from any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cdpr/core/result.hpp"
#include "cdpr/sim/grbl_sim_motion.hpp"

namespace cdpr {
class RobotModel;
struct BoardConfig;
struct SimBoardConfig;
}  // namespace cdpr

namespace cdpr::sim {

struct GrblSimOptions {
  bool classic = false;
  int rx_buffer_bytes = 0;  ///< reported ring size (usable = size - 1); 0 = 128 classic / 1024 grblHAL
  int planner_blocks = 0;   ///< 0 = 15 classic / 35 grblHAL
  int axes = 4;             ///< 3..6 (a real classic grbl has 3)
  /// Settings applied over the factory defaults ($100=250 steps/mm ...).
  std::vector<std::pair<int, double>> settings;
  SimAxes work_offset_mm{};  ///< WCO reported with WPos ($10 bit 0 clear)
  double garbage_line_rate = 0.0;  ///< per reply line: also send a line of noise bytes
  /// > 0: the board is still booting when the port opens: for this long it reads nothing (bytes
  /// wait in the serial buffer), then prints its banner unasked and handles what waited (a soft
  /// reset sent during boot gives a second banner), as real grblHAL does after power-up.
  double boot_s = 0.0;
  /// Non-empty: a symlink at this path names the current pty (like /dev/serial/by-id/...):
  /// unplug() removes it, replug() points it at the new pty. Replaced if it exists.
  std::string link_path;
  std::uint64_t seed = 1;
};

/// Options from the config's sim.board section; with preload_settings, $100-$133 from the model.
GrblSimOptions grbl_sim_options(const SimBoardConfig& sim, const RobotModel* model, const BoardConfig* board);

struct GrblSimStats {
  std::uint64_t lines_received = 0;
  std::uint64_t oks = 0;
  std::uint64_t errors = 0;
  std::uint64_t status_reports = 0;
  std::uint64_t rx_overflow_bytes = 0;  ///< bytes dropped because the host overfilled the RX buffer
  std::uint64_t resets = 0;
  std::uint64_t blocks_planned = 0;
  std::size_t peak_rx_used = 0;         ///< most bytes ever waiting in the RX buffer
  std::size_t rx_usable = 0;
};

class GrblSim {
 public:
  static Result<std::unique_ptr<GrblSim>> start(const GrblSimOptions& options);
  ~GrblSim();
  GrblSim(const GrblSim&) = delete;
  GrblSim& operator=(const GrblSim&) = delete;

  /// The device path the host opens (/dev/pts/N); a new one after replug().
  std::string port_path() const;
  SimSteps position_steps() const;
  SimAxes position_mm() const;
  GrblSimStats stats() const;
  std::string state_name() const;
  bool moving() const;
  double setting(int n) const;

  // Fault injection.
  void trigger_alarm(int code);        ///< e.g. 1: hard limit; stops at once, waits for a reset
  void set_silent(bool silent);        ///< stops answering and stepping (firmware hang)
  /// Closes the pty master (the host reads EIO) and removes the link_path symlink. The board
  /// keeps running what it had buffered, like a USB board whose cable was pulled.
  void unplug();
  /// Opens a new pty (and points link_path at it), like the cable plugged back in. With
  /// `power_cycled` the board lost power meanwhile: position 0, buffers empty, in alarm when
  /// homing is enabled ($22), and it prints its banner unasked.
  Result<void> replug(bool power_cycled);
  void fail_gcode_line(std::uint64_t nth, int code);  ///< the nth motion line answers error:code
  void drop_ok(std::uint64_t nth);     ///< the nth `ok` from now is never sent (a corrupted reply)

  struct State;

 private:
  GrblSim() = default;
  std::unique_ptr<State> s_;
};

}  // namespace cdpr::sim
