// The integration tests' ear on a daemon's bus: keeps the latest CDPR_STATE and CDPR_HEALTH and
// every CDPR_COMMAND_ACK, and waits for a condition on them with a timeout (a daemon that never
// gets there fails the test instead of hanging it).
#pragma once

#include <chrono>
#include <fstream>
#include <memory>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "run_program.hpp"

namespace cdpr::test {

inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Listener {
  explicit Listener(const std::string& url) : bus(std::move(*io::open_lcm_bus(url))) {
    (void)bus->subscribe("CDPR_HEALTH", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::health_t>(d)) health = *m, ++healths;
    });
    (void)bus->subscribe("CDPR_STATE", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::state_t>(d)) state = *m, ++states;
    });
    (void)bus->subscribe("CDPR_COMMAND_ACK", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::command_ack_t>(d)) acks.push_back(*m);
    });
  }
  template <class Pred>
  bool wait_until(Pred pred, double timeout_s) {
    const double end = now_s() + timeout_s * test_time_scale();
    while (now_s() < end) {
      (void)bus->handle(0.05);
      if (pred()) return true;
    }
    return false;
  }
  std::unique_ptr<io::Bus> bus;
  cdpr::health_t health;
  cdpr::state_t state;
  int healths = 0, states = 0;
  std::vector<cdpr::command_ack_t> acks;
};

}  // namespace cdpr::test
