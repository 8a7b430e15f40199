#include "single_instance.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include <cdpr/health_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/io/lcm_channels.hpp"

namespace cdpr::runtime {

namespace {
std::string hex(std::int64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(id));
  return buf;
}
}  // namespace

Result<io::FileLock> lock_state_dir(const std::string& state_dir, std::int64_t instance_id, const std::string& lcm_url) {
  std::error_code ec;
  std::filesystem::create_directories(state_dir, ec);
  if (ec) return fail("state directory " + state_dir + ": " + ec.message());
  const std::string who = "pid " + std::to_string(::getpid()) + "\ninstance " + hex(instance_id) + "\nlcm " + lcm_url + "\n";
  auto lock = io::FileLock::acquire(state_dir + "/cdpr-servod.lock", who);
  if (!lock) {
    return fail("state directory " + state_dir + " is in use: " + lock.error().message +
                "; one daemon per robot: stop the other one first");
  }
  return lock;
}

Result<void> check_lcm_url_unused(const std::string& url, double listen_s) {
  if (url.rfind("udpm://", 0) != 0) return {};
  auto bus = io::open_lcm_bus(url);
  if (!bus) return fail("LCM " + url + ": " + bus.error().message);
  std::string heard;
  auto note = [&heard](std::string_view channel, std::span<const std::uint8_t> data) {
    if (!heard.empty()) return;
    std::int64_t id = 0;
    if (channel == io::kStateChannel) {
      if (auto m = io::decode_message<cdpr::state_t>(data)) id = m->instance_id;
    } else if (auto m = io::decode_message<cdpr::health_t>(data)) {
      id = m->instance_id;
    }
    heard = std::string(channel) + (id != 0 ? " (instance " + hex(id) + ")" : "");
  };
  if (auto r = (*bus)->subscribe(std::string(io::kStateChannel) + "|" + io::kHealthChannel, note); !r) {
    return fail("LCM " + url + ": " + r.error().message);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(listen_s);
  while (heard.empty()) {
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) break;
    if (auto r = (*bus)->handle(left); !r) return fail("LCM " + url + ": " + r.error().message);
  }
  if (heard.empty()) return {};
  return fail("another cdpr-servod publishes " + heard + " on " + url +
              "; one daemon per robot: stop it first, or give this one its own --lcm-url");
}

}  // namespace cdpr::runtime
