// Fuzz target: any bytes as a CDPR_COMMAND message, through the daemon's path: the typed LCM
// decode (fingerprint, array-count pre-check, the generated decoder, trailing bytes), then the
// command parser on what decoded. A wrong type hash, a truncated or corrupt message gives a
// one-line reason; never a crash, UB, a huge allocation or an escaping exception.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include <cdpr/command_t.hpp>

#include "cdpr/control/controller.hpp"
#include "cdpr/io/lcm_bus.hpp"

namespace {

void check_reason(const std::string& m) {
  if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto msg = cdpr::io::decode_message<cdpr::command_t>(std::span<const std::uint8_t>(data, size));
  if (!msg) {
    check_reason(msg.error().message);
    return 0;
  }
  if (msg->arg_count != static_cast<std::int32_t>(msg->args.size())) __builtin_trap();
  // Path files are read by load_path_points, not here: the fuzzer must not open files it names.
  if (auto cmd = cdpr::control::parse_command(msg->id, msg->name, msg->args, msg->text); !cmd) {
    check_reason(cmd.error().message);
  }
  return 0;
}
