#include "cdpr/io/lcm_bus.hpp"

#include <lcm/lcm.h>
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <regex>

namespace cdpr::io {

std::string select_lcm_url(std::string_view cli_url, const char* env_value, std::string_view config_url) {
  if (!cli_url.empty()) return std::string(cli_url);
  if (env_value != nullptr && env_value[0] != '\0') return env_value;
  return std::string(config_url);
}

std::string select_lcm_url(std::string_view cli_url, std::string_view config_url) {
  return select_lcm_url(cli_url, std::getenv("LCM_DEFAULT_URL"), config_url);
}

namespace {

class LcmBus final : public Bus {
 public:
  LcmBus(lcm_t* lcm, std::string url) : lcm_(lcm), url_(std::move(url)) {}
  ~LcmBus() override {
    for (auto& s : subs_) lcm_unsubscribe(lcm_, s->sub);
    lcm_destroy(lcm_);
  }
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  Result<void> publish(std::string_view channel, std::span<const std::uint8_t> data) override {
    if (data.size() > static_cast<std::size_t>(0x7fffffff)) return fail("LCM publish: message too large");
    const std::string ch(channel);
    if (lcm_publish(lcm_, ch.c_str(), data.data(), static_cast<unsigned int>(data.size())) != 0) {
      return fail("LCM publish on " + ch + " failed (" + url_ + ")");
    }
    return {};
  }

  Result<void> subscribe(const std::string& channel_regex, BusHandler handler) override {
    auto s = std::make_unique<Sub>();
    s->handler = std::move(handler);
    s->sub = lcm_subscribe(lcm_, channel_regex.c_str(), &LcmBus::on_message, s.get());
    if (s->sub == nullptr) return fail("LCM subscribe to '" + channel_regex + "' failed");
    subs_.push_back(std::move(s));
    return {};
  }

  Result<int> handle(double timeout_s) override {
    const int fd = lcm_get_fileno(lcm_);
    int handled = 0;
    int wait_ms = timeout_s <= 0 ? 0 : static_cast<int>(std::ceil(timeout_s * 1000.0));
    for (;;) {
      // poll + lcm_handle rather than lcm_handle_timeout: the same call can then drain every
      // message already queued without blocking once more.
      pollfd p{fd, POLLIN, 0};
      const int r = ::poll(&p, 1, wait_ms);
      if (r < 0) {
        if (errno == EINTR) return handled;
        return fail(std::string("LCM poll failed: ") + std::strerror(errno));
      }
      if (r == 0) return handled;
      if (lcm_handle(lcm_) != 0) return fail("LCM receive failed (" + url_ + ")");
      ++handled;
      wait_ms = 0;
    }
  }

  const std::string& url() const override { return url_; }

 private:
  struct Sub {
    BusHandler handler;
    lcm_subscription_t* sub = nullptr;
  };
  static void on_message(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
    auto* s = static_cast<Sub*>(user);
    s->handler(channel, std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size));
  }

  lcm_t* lcm_;
  std::string url_;
  std::vector<std::unique_ptr<Sub>> subs_;
};

}  // namespace

Result<std::unique_ptr<Bus>> open_lcm_bus(const std::string& url) {
  lcm_t* lcm = lcm_create(url.c_str());
  if (lcm == nullptr) {
    return fail("cannot open LCM on '" + url + "' (bad URL, or multicast not available: see LCM's message above)");
  }
  return std::unique_ptr<Bus>(new LcmBus(lcm, url));
}

// ---------------------------------------------------------------------------------------------

struct MemoryBus::Sub {
  std::regex pattern;
  BusHandler handler;
};

Result<void> MemoryBus::publish(std::string_view channel, std::span<const std::uint8_t> data) {
  if (!fail_reason_.empty()) {
    std::string r = std::move(fail_reason_);
    fail_reason_.clear();
    return fail(r);
  }
  Message m{std::string(channel), std::vector<std::uint8_t>(data.begin(), data.end())};
  pending_.push_back(m);
  published_.push_back(std::move(m));
  return {};
}

Result<void> MemoryBus::subscribe(const std::string& channel_regex, BusHandler handler) {
  try {
    subs_.push_back(std::make_shared<Sub>(Sub{std::regex(channel_regex), std::move(handler)}));
  } catch (const std::regex_error&) {
    return fail("bad channel pattern '" + channel_regex + "'");
  }
  return {};
}

Result<int> MemoryBus::handle(double /*timeout_s*/) {
  std::vector<Message> batch;
  batch.swap(pending_);  // handlers may publish; those go out on the next handle()
  int handled = 0;
  for (const auto& m : batch) {
    for (const auto& s : subs_) {
      if (std::regex_match(m.channel, s->pattern)) {
        s->handler(m.channel, m.data);
        ++handled;
      }
    }
  }
  return handled;
}

namespace lcm_detail {

namespace {
bool read_i32(std::span<const std::uint8_t> d, std::size_t at, std::int32_t& out) {
  if (at + 4 > d.size()) return false;
  const std::uint32_t v = (std::uint32_t{d[at]} << 24) | (std::uint32_t{d[at + 1]} << 16) |
                          (std::uint32_t{d[at + 2]} << 8) | std::uint32_t{d[at + 3]};
  out = static_cast<std::int32_t>(v);
  return true;
}

// Every string is walked, not only those before the first array: the generated decoders check a
// string length only against what is left, so a negative one passes, and INT32_MIN then wraps to
// a 2 GB copy out of the packet (found by fuzzing the daemon's command decode: the text field).
// Walks an encoded message field by field (the layouts of lcm/*.lcm: hash first, nested types
// inline without their hash, strings as i32 length including the NUL, booleans one byte).
// Running out of data is not this check's business (decode() reports truncation): the walk
// then stops and the message counts as plausible; only a count or string length that cannot
// fit in what is left makes it implausible. The layouts below must follow lcm/*.lcm: a field
// added before a count shifts it (LcmMessages.CorruptCountsOfReceivedTypesAreErrors catches that).
class Walk {
 public:
  explicit Walk(std::span<const std::uint8_t> d) : d_(d), at_(8) {}
  bool ok() const { return !bad_; }
  void skip(std::size_t n) {
    if (ended_ || bad_) return;
    if (n > d_.size() - std::min(at_, d_.size())) {
      ended_ = true;
      return;
    }
    at_ += n;
  }
  void string() {
    std::int32_t len = 0;
    if (!next_i32(len)) return;
    if (len < 1 || static_cast<std::size_t>(len) > remaining()) {
      bad_ = true;
      return;
    }
    at_ += static_cast<std::size_t>(len);
  }
  /// Reads an array count whose elements take at least `min_bytes_each` (all arrays sized by it).
  std::size_t count(std::size_t min_bytes_each) {
    std::int32_t n = 0;
    if (!next_i32(n)) return 0;
    if (n < 0 || static_cast<std::size_t>(n) > remaining() / min_bytes_each) {
      bad_ = true;
      return 0;
    }
    return static_cast<std::size_t>(n);
  }

 private:
  std::size_t remaining() const { return d_.size() - at_; }
  bool next_i32(std::int32_t& out) {
    if (ended_ || bad_) return false;
    if (!read_i32(d_, at_, out)) {
      ended_ = true;
      return false;
    }
    at_ += 4;
    return true;
  }
  std::span<const std::uint8_t> d_;
  std::size_t at_;
  bool ended_ = false;
  bool bad_ = false;
};

constexpr std::size_t kPose = 16;                      // pose2_t: two doubles
constexpr std::size_t kLandmarkMin = 4 + 1 + 8 + 16 + 64;  // landmark_t with an empty name
constexpr std::size_t kThreadHealthMin = 4 + 1 + 4 * 8 + 3 * 8;

}  // namespace

bool counts_plausible(std::string_view type_name, std::span<const std::uint8_t> data) {
  Walk w(data);
  if (type_name == "command_t") {
    w.skip(16);  // utime, id
    w.string();  // name
    w.skip(8 * w.count(8));  // args
    w.string();  // text
  } else if (type_name == "command_ack_t") {
    w.skip(24);  // utime, instance_id, id
    w.string();  // name
    w.skip(3);   // accepted, done, succeeded
    w.string();  // reason
    w.count(8);  // error_mm
  } else if (type_name == "state_t") {
    w.skip(24);  // utime, instance_id, sequence
    w.string();  // mode
    w.string();  // fault
    w.skip(8 + 1 + 8);                                 // active_command_id, homed, calibration_generation
    w.skip(3 * kPose + 1 + 16 + 8 + kPose);            // commanded ... correction
    w.count(3 * 8);                                    // cable_length_mm, target_steps, reported_steps
  } else if (type_name == "landmarks_t") {
    w.skip(24);  // utime, frame_utime, frame_sequence
    w.string();  // mode
    w.skip(8);   // vision_time_s
    for (std::size_t i = w.count(kLandmarkMin); i > 0 && w.ok(); --i) {
      w.string();                 // landmark_t.name
      w.skip(kLandmarkMin - 5);   // size_mm, center_px, corners_px
    }
  } else if (type_name == "health_t") {
    w.skip(10 * 8);  // utime, instance_id ... frames_lost ... latency_max_s
    for (std::size_t i = w.count(kThreadHealthMin); i > 0 && w.ok(); --i) {
      w.string();                    // thread_health_t.name
      w.skip(kThreadHealthMin - 5);  // loop_mean_s ... loop_max_total_s
    }
    w.string();  // camera_status
    w.string();  // link_status
    w.skip(2 * 8 + 4 + 15 * 8 + 6 * 8 + 8);  // reopens, reconnects, latency_frames ... frames_partial
    w.string();  // drift_status
  } else if (type_name == "image_t") {
    w.skip(4 * 8 + 5 * 4);  // utime, instance_id, frame_utime, frame_sequence, sizes, step
    w.count(1);             // jpeg
  } else if (type_name == "drift_t") {
    w.skip(16);           // utime, instance_id
    w.string();           // verdict
    w.string();           // message
    w.skip(4 + 4 + 8 + 8);  // observations, skipped_inconsistent, cusum, model_error_mm
    const std::size_t n = w.count(2 * 5 + 3 * 16 + 8);
    for (std::size_t i = 0; i < n && w.ok(); ++i) w.string();  // named_parameter
    for (std::size_t i = 0; i < n && w.ok(); ++i) w.string();  // named_unit
    w.skip(n * (3 * 16 + 8));  // named_change, named_sigma, named_rate_per_h, named_score
    w.skip(1);                 // self_calibration_usable
    w.string();                // self_calibration
  } else if (type_name == "calibration_t") {
    w.skip(8);   // utime
    w.string();  // source
    w.skip(1);   // applied
    w.string();  // reason
    w.count(kPose + 16 + 8 + 8 + 8);
  }
  return w.ok();
}

}  // namespace lcm_detail

}  // namespace cdpr::io
