// Helpers for the lock-free stress tests: item counts scaled by CDPR_STRESS_SCALE (e.g. 0.1
// under ThreadSanitizer, which is ~10x slower) and a seeded per-thread pause pattern that makes
// producer and consumer run at different, changing speeds.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <random>

namespace cdpr::test {

inline std::uint64_t stress_items(std::uint64_t n) {
  const char* s = std::getenv("CDPR_STRESS_SCALE");
  const double scale = s != nullptr ? std::atof(s) : 1.0;
  const auto scaled = static_cast<std::uint64_t>(static_cast<double>(n) * (scale > 0 ? scale : 1.0));
  return scaled < 1000 ? 1000 : scaled;
}

/// Busy-waits a seeded, bursty number of iterations: long stretches at full speed, then stalls.
class Pacer {
 public:
  Pacer(std::uint32_t seed, int stall_one_in, int stall_spins) : rng_(seed), one_in_(stall_one_in), spins_(stall_spins) {}
  void step() {
    if (one_in_ <= 0) return;
    if (std::uniform_int_distribution<int>(0, one_in_ - 1)(rng_) != 0) return;
    for (int i = 0; i < spins_; ++i) sink_ = sink_ + static_cast<std::uint64_t>(i);
  }

 private:
  std::mt19937 rng_;
  int one_in_;
  int spins_;
  volatile std::uint64_t sink_ = 0;
};

}  // namespace cdpr::test
