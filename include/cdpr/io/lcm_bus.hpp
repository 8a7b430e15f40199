// The message bus (DESIGN.md `Bus`): publish bytes on a channel, subscribe handlers to channel
// patterns, dispatch received messages with a timeout. open_lcm_bus() is the real LCM 1.3
// implementation; MemoryBus is the in-process test double. Typed helpers encode and decode the
// generated cdpr::*_t messages; a malformed message is an error result, never a crash.
// Threads: one Bus object belongs to one thread (the daemon's lcm thread); handlers run on
// the thread that calls handle().
#pragma once

#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::io {

/// Called with the channel name and the encoded message (valid only during the call).
using BusHandler = std::function<void(std::string_view channel, std::span<const std::uint8_t> data)>;

class Bus {
 public:
  virtual ~Bus() = default;
  virtual Result<void> publish(std::string_view channel, std::span<const std::uint8_t> data) = 0;
  /// `channel_regex` is matched against the whole channel name (LCM's rule).
  virtual Result<void> subscribe(const std::string& channel_regex, BusHandler handler) = 0;
  /// Dispatches received messages: waits up to timeout_s for the first, then handles whatever
  /// else is already pending. Returns how many were handled (0 on timeout).
  virtual Result<int> handle(double timeout_s) = 0;
  /// The URL this bus was opened with.
  virtual const std::string& url() const = 0;
};

/// Opens real LCM on `url` (udpm://..., memq://, file://...); fails with LCM's complaint.
Result<std::unique_ptr<Bus>> open_lcm_bus(const std::string& url);

/// The URL rule of every program: --lcm-url if given, else the LCM_DEFAULT_URL environment
/// value if set and non-empty, else the config's lcm.url. Pure (env passed in, may be null).
std::string select_lcm_url(std::string_view cli_url, const char* env_value, std::string_view config_url);
/// select_lcm_url() with the process's LCM_DEFAULT_URL.
std::string select_lcm_url(std::string_view cli_url, std::string_view config_url);

/// In-process Bus: what is published is recorded and delivered to matching subscribers on the
/// next handle(). handle() never sleeps (a test double must not make tests timing dependent).
class MemoryBus final : public Bus {
 public:
  struct Message {
    std::string channel;
    std::vector<std::uint8_t> data;
  };
  Result<void> publish(std::string_view channel, std::span<const std::uint8_t> data) override;
  Result<void> subscribe(const std::string& channel_regex, BusHandler handler) override;
  Result<int> handle(double timeout_s) override;
  const std::string& url() const override { return url_; }
  /// Everything published so far, in order.
  const std::vector<Message>& published() const { return published_; }
  /// Makes the next publish() fail (to test error paths).
  void fail_next_publish(std::string reason) { fail_reason_ = std::move(reason); }

 private:
  struct Sub;
  std::vector<std::shared_ptr<Sub>> subs_;
  std::vector<Message> published_;
  std::vector<Message> pending_;
  std::string fail_reason_;
  std::string url_ = "memory://";
};

/// Encodes `msg` (a generated LCM type) into `scratch` (reused; grows only when needed) and
/// publishes it.
template <class Msg>
Result<void> publish_message(Bus& bus, std::string_view channel, const Msg& msg, std::vector<std::uint8_t>& scratch) {
  const int size = msg.getEncodedSize();
  if (size < 0) return fail("cannot encode " + std::string(Msg::getTypeName()));
  if (scratch.size() < static_cast<std::size_t>(size)) scratch.resize(static_cast<std::size_t>(size));
  const int n = msg.encode(scratch.data(), 0, size);
  if (n != size) return fail("cannot encode " + std::string(Msg::getTypeName()));
  return bus.publish(channel, std::span<const std::uint8_t>(scratch.data(), static_cast<std::size_t>(n)));
}

namespace lcm_detail {
/// Generated decoders trust the array counts they read and resize() before checking the
/// remaining length, so a corrupt count could ask for gigabytes. Types received from the
/// network get a bounds pre-check of their counts here (command_t, command_ack_t, state_t,
/// landmarks_t, health_t, calibration_t, image_t, drift_t); true = plausible.
bool counts_plausible(std::string_view type_name, std::span<const std::uint8_t> data);
}  // namespace lcm_detail

/// Decodes a generated LCM type; wrong type (fingerprint), truncated or corrupt data is an error.
template <class Msg>
Result<Msg> decode_message(std::span<const std::uint8_t> data) {
  const std::string type = Msg::getTypeName();
  if (data.size() > static_cast<std::size_t>(0x7fffffff)) return fail("LCM " + type + ": message too large");
  // Every LCM message starts with its type's 64-bit fingerprint (big-endian): a different one is
  // another type on this channel (another program, or another version of these types).
  if (data.size() < 8) return fail("LCM " + type + ": " + std::to_string(data.size()) + " bytes is too short for a message");
  std::uint64_t fingerprint = 0;
  for (std::size_t i = 0; i < 8; ++i) fingerprint = (fingerprint << 8) | data[i];
  if (fingerprint != static_cast<std::uint64_t>(Msg::getHash())) {
    char hex[80];
    std::snprintf(hex, sizeof hex, "fingerprint %016llx, expected %016llx",
                  static_cast<unsigned long long>(fingerprint), static_cast<unsigned long long>(Msg::getHash()));
    return fail("LCM " + type + ": wrong message type (" + hex + "; another type or another version on this channel)");
  }
  if (!lcm_detail::counts_plausible(type, data)) return fail("LCM " + type + ": malformed message (bad array count or string length)");
  Msg msg;
  int n = -1;
  try {
    n = msg.decode(data.data(), 0, static_cast<int>(data.size()));
  } catch (const std::exception&) {
    n = -1;  // a corrupt string length makes the generated code throw from std::string/vector
  }
  if (n < 0) return fail("LCM " + type + ": malformed message (" + std::to_string(data.size()) + " bytes)");
  if (static_cast<std::size_t>(n) != data.size()) {
    return fail("LCM " + type + ": " + std::to_string(data.size() - static_cast<std::size_t>(n)) +
                " trailing bytes after the message");
  }
  return msg;
}

}  // namespace cdpr::io
