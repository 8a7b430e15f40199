// Fuzz target: any bytes as what a grbl board sends, split into lines as the link splits them,
// through the host's parser: noise removal, line classification, status reports, the welcome
// banner, [OPT:] and the error / alarm texts. Each gives a value or a one-line reason: never a
// crash, UB or an exception; a parsed status keeps its axis count in range.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "cdpr/io/grbl_protocol.hpp"

namespace {

void check_reason(const std::string& m) {
  if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();
}

void parse_one(std::string line) {
  line.resize(cdpr::io::clean_line(line.data(), line.size()));
  const cdpr::io::GrblLine l = cdpr::io::classify_line(line);
  switch (l.kind) {
    case cdpr::io::GrblLineKind::error: (void)cdpr::io::grbl_error_text(l.code); break;
    case cdpr::io::GrblLineKind::alarm: (void)cdpr::io::grbl_alarm_text(l.code); break;
    case cdpr::io::GrblLineKind::feedback: (void)cdpr::io::parse_opt(l.text); break;
    default: break;
  }
  (void)cdpr::io::parse_welcome(line);
  if (auto s = cdpr::io::parse_status(line); !s) {
    check_reason(s.error().message);
  } else if (s->axes < 0 || s->axes > cdpr::io::kGrblMaxAxes) {
    __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::size_t start = 0;
  for (std::size_t i = 0; i <= bytes.size(); ++i) {
    if (i == bytes.size() || bytes[i] == '\n' || bytes[i] == '\r') {
      parse_one(std::string(bytes.substr(start, i - start)));
      start = i + 1;
    }
  }
  return 0;
}
