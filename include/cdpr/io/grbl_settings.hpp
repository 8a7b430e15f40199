// The grbl settings the robot model implies, and how a board's `$$` differs from them:
// $100-$103 steps/mm (drive model), $110-$113 max rate (mm/min) and $120-$123 acceleration
// (mm/s^2) from board:, $130-$133 max travel (cable_max_mm - cable_min_mm), and on grblHAL
// $376=0 (else axis A is treated as rotary and its feed is computed differently).
// Pure functions, any thread.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cdpr/io/board_options.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::io {

struct GrblSettingCheck {
  int number = 0;
  std::string name;  ///< e.g. "X steps/mm"
  double expected = 0;
  std::optional<double> actual;  ///< nullopt: the board does not have it
  bool matches = false;
};

/// Expected settings for the four cable axes (axis letters from board.axis_letters, in the
/// board's XYZABC numbering). `grblhal` adds $376=0.
std::map<int, double> expected_grbl_settings(const RobotModel& model, const BoardConfig& board, bool grblhal);

/// Compares with what `$$` printed (values as printed: 3 decimals).
std::vector<GrblSettingCheck> check_grbl_settings(const std::map<int, double>& expected,
                                                  const std::map<int, double>& actual);

/// `$N=V` with enough decimals for the board to hold the value (steps/mm: 4).
std::string format_grbl_setting(int number, double value);

}  // namespace cdpr::io
