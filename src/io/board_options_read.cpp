#include "cdpr/io/board_options.hpp"

#include <algorithm>
#include <cctype>

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

namespace {
const int kBauds[] = {9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000, 2000000};
}  // namespace

void parse_board_section(YamlMap& m, BoardConfig& out) {
  if (m.read("port", out.port) && out.port.empty()) m.fail("port", "must not be empty");
  if (m.read("baud", out.baud) && std::find(std::begin(kBauds), std::end(kBauds), out.baud) == std::end(kBauds)) {
    m.fail("baud", "unsupported baud rate " + std::to_string(out.baud) +
                       " (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000, 2000000)");
  }
  m.read("status_poll_rate_hz", out.status_poll_rate_hz, Range{0.5, 200});
  m.read("response_timeout_s", out.response_timeout_s, Range{0.05, 60});
  m.read("rx_buffer_bytes", out.rx_buffer_bytes, Range{0, 65536});
  if (out.rx_buffer_bytes != 0 && out.rx_buffer_bytes < 32) {
    m.fail("rx_buffer_bytes", "must be 0 (from the board) or at least 32");
  }
  m.read("unlock_on_startup", out.unlock_on_startup);
  if (m.read("axis_letters", out.axis_letters)) {
    std::string s = out.axis_letters;
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    bool ok = s.size() == 4;
    for (std::size_t i = 0; ok && i < s.size(); ++i) {
      ok = grbl_axis_index(s[i]) >= 0 && s.find(s[i]) == i;
    }
    if (!ok) m.fail("axis_letters", "expected 4 distinct letters of " + std::string(kGrblAxisLetters) + ", got '" +
                                         out.axis_letters + "'");
    out.axis_letters = s;
  }
  m.read("max_rate_mm_min", out.max_rate_mm_min, Range{1, 1e6});
  m.read("acceleration_mm_s2", out.acceleration_mm_s2, Range{1, 1e6});
  if (auto reopen = m.map("reopen")) {
    reopen->read("initial_s", out.reopen_initial_s, Range{0.001, 3600});
    reopen->read("factor", out.reopen_factor, Range{1, 100});
    reopen->read("max_s", out.reopen_max_s, Range{0.001, 3600});
    reopen->finish();
    if (out.reopen_max_s < out.reopen_initial_s) m.fail("reopen", "max_s must be at least initial_s");
  }
  m.finish();
}

}  // namespace cdpr
