// board:, control: and sim: config sections: documented defaults, and every error class names
// the file, the line and the key path.
#include <gtest/gtest.h>

#include <string>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kMinimal = test::kMinimalConfig;
std::string error_of(const std::string& extra) { return test::config_error(kMinimal + extra, "t.yaml"); }

TEST(ConfigBoard, DefaultsAndDocumentedFile) {
  const Config m = parse_config(kMinimal, "m.yaml");
  EXPECT_EQ(m.board.port, "sim");  // the embedded default: the simulated board
  EXPECT_EQ(m.board.baud, 115200);
  EXPECT_EQ(m.board.axis_letters, "XYZA");
  EXPECT_EQ(m.board.rx_buffer_bytes, 0);
  EXPECT_DOUBLE_EQ(m.control.loop_rate_hz, 500.0);
  EXPECT_FALSE(m.sim.board.classic);
  const Config d = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  EXPECT_EQ(d.board.port, m.board.port);
  EXPECT_DOUBLE_EQ(d.board.status_poll_rate_hz, m.board.status_poll_rate_hz);
  EXPECT_DOUBLE_EQ(d.board.response_timeout_s, m.board.response_timeout_s);
  EXPECT_EQ(d.control.max_queued_lines, m.control.max_queued_lines);
  EXPECT_DOUBLE_EQ(d.board.reopen_initial_s, m.board.reopen_initial_s);
  EXPECT_DOUBLE_EQ(d.board.reopen_factor, m.board.reopen_factor);
  EXPECT_DOUBLE_EQ(d.board.reopen_max_s, m.board.reopen_max_s);
  EXPECT_EQ(d.sim.seed, m.sim.seed);
  const Config s = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  EXPECT_NE(s.sim.true_geometry.effective_diameter_mm[0], 0.0);
}

TEST(ConfigBoard, ValuesAreRead) {
  const Config c = parse_config(std::string(kMinimal) + R"(board:
  port: /dev/ttyUSB1
  baud: 230400
  axis_letters: xyzb
  rx_buffer_bytes: 255
  unlock_on_startup: true
  reopen: {initial_s: 0.25, factor: 3, max_s: 4}
control: {loop_rate_hz: 250, max_queued_lines: 8, max_lines_in_flight: 3}
sim:
  seed: 7
  board: {classic: true, planner_blocks: 16, preload_settings: false}
  true_geometry: {zero_length_error_mm: [1, 2, 3, 4]}
)", "t.yaml");
  EXPECT_EQ(c.board.port, "/dev/ttyUSB1");
  EXPECT_EQ(c.board.baud, 230400);
  EXPECT_EQ(c.board.axis_letters, "XYZB");
  EXPECT_EQ(c.board.rx_buffer_bytes, 255);
  EXPECT_TRUE(c.board.unlock_on_startup);
  EXPECT_DOUBLE_EQ(c.board.reopen_initial_s, 0.25);
  EXPECT_DOUBLE_EQ(c.board.reopen_factor, 3.0);
  EXPECT_DOUBLE_EQ(c.board.reopen_max_s, 4.0);
  EXPECT_DOUBLE_EQ(c.control.loop_rate_hz, 250.0);
  EXPECT_EQ(c.control.max_queued_lines, 8);
  EXPECT_EQ(c.control.max_lines_in_flight, 3);
  EXPECT_EQ(c.sim.seed, 7u);
  EXPECT_TRUE(c.sim.board.classic);
  EXPECT_EQ(c.sim.board.planner_blocks, 16);
  EXPECT_FALSE(c.sim.board.preload_settings);
  EXPECT_DOUBLE_EQ(c.sim.true_geometry.zero_length_error_mm[3], 4.0);
}

TEST(ConfigBoard, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of("board:\n  baud: 12345\n"),
            "t.yaml:4: board.baud: unsupported baud rate 12345 (9600, 19200, 38400, 57600, 115200, 230400, 460800, "
            "500000, 921600, 1000000, 2000000)");
  EXPECT_EQ(error_of("board:\n  port: ''\n"), "t.yaml:4: board.port: must not be empty");
  EXPECT_EQ(error_of("board:\n  axis_letters: XYZ\n"),
            "t.yaml:4: board.axis_letters: expected 4 distinct letters of XYZABCUVW, got 'XYZ'");
  EXPECT_EQ(error_of("board:\n  axis_letters: XXZA\n"),
            "t.yaml:4: board.axis_letters: expected 4 distinct letters of XYZABCUVW, got 'XXZA'");
  EXPECT_EQ(error_of("board:\n  rx_buffer_bytes: 10\n"),
            "t.yaml:4: board.rx_buffer_bytes: must be 0 (from the board) or at least 32");
  EXPECT_NE(error_of("board:\n  response_timeout_s: 0\n").find("board.response_timeout_s"), std::string::npos);
  EXPECT_NE(error_of("board:\n  status_poll_rate_hz: fast\n").find("expected a number"), std::string::npos);
  EXPECT_NE(error_of("board:\n  max_rate_mm_min: [1, 2, 3]\n").find("expected a list of 4 values"), std::string::npos);
  EXPECT_NE(error_of("board:\n  acceleration_mm_s2: [1, 2, 3, 0]\n").find("board.acceleration_mm_s2"),
            std::string::npos);
  EXPECT_NE(error_of("board:\n  unlock_on_startup: maybe\n").find("board.unlock_on_startup"), std::string::npos);
  EXPECT_EQ(error_of("board:\n  parity: even\n"), "t.yaml:4: board.parity: unknown key");
  EXPECT_EQ(error_of("board:\n  reopen: {initial_s: 5, max_s: 1}\n"),
            "t.yaml:4: board.reopen: max_s must be at least initial_s");
  EXPECT_NE(error_of("board:\n  reopen: {factor: 0.5}\n").find("board.reopen.factor"), std::string::npos);
  EXPECT_NE(error_of("board:\n  reopen: {delay: 1}\n").find("board.reopen.delay: unknown key"), std::string::npos);
}

TEST(ConfigControl, ErrorsNameFileLineAndKey) {
  EXPECT_NE(error_of("control:\n  loop_rate_hz: 0\n").find("t.yaml:4: control.loop_rate_hz"), std::string::npos);
  EXPECT_NE(error_of("control:\n  max_queued_lines: 0\n").find("control.max_queued_lines"), std::string::npos);
  EXPECT_NE(error_of("control:\n  max_lines_in_flight: -1\n").find("control.max_lines_in_flight"), std::string::npos);
  EXPECT_EQ(error_of("control:\n  lookahead: 3\n"), "t.yaml:4: control.lookahead: unknown key");
}

TEST(ConfigSim, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of("sim:\n  board:\n    rx_buffer_bytes: 20\n"),
            "t.yaml:5: sim.board.rx_buffer_bytes: must be 0 (default) or at least 64");
  EXPECT_EQ(error_of("sim:\n  board:\n    planner_blocks: 1\n"),
            "t.yaml:5: sim.board.planner_blocks: must be 0 (default) or at least 2");
  EXPECT_NE(error_of("sim:\n  board:\n    garbage_line_rate: 2\n").find("sim.board.garbage_line_rate"),
            std::string::npos);
  EXPECT_EQ(error_of("sim:\n  true_geometry:\n    effective_diameter_mm: [70, 0, 70, 70]\n"),
            "t.yaml:5: sim.true_geometry.effective_diameter_mm: all 0 (nominal) or each at least 1 mm");
  EXPECT_NE(error_of("sim:\n  true_geometry:\n    anchor_offsets_mm: [[0, 0], [0, 0], [0, 0]]\n")
                .find("sim.true_geometry.anchor_offsets_mm"),
            std::string::npos);
  EXPECT_NE(error_of("sim:\n  true_geometry:\n    zero_length_error_mm: [0, 0, 0, 500]\n")
                .find("sim.true_geometry.zero_length_error_mm"),
            std::string::npos);
  EXPECT_NE(error_of("sim:\n  true_geometry:\n    cable_stiffness_N_per_mm: 0\n").find("cable_stiffness_N_per_mm"),
            std::string::npos);
  EXPECT_NE(error_of("sim:\n  seed: -1\n").find("sim.seed"), std::string::npos);
  EXPECT_EQ(error_of("sim:\n  noise: 1\n"), "t.yaml:4: sim.noise: unknown key");
}

}  // namespace
}  // namespace cdpr
