#include "cdpr/io/lcm_bus.hpp"

#include <lcm/lcm.h>
#include <poll.h>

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
}  // namespace

bool counts_plausible(std::string_view type_name, std::span<const std::uint8_t> data) {
  if (type_name != "command_t") return true;
  // command_t: hash(8) utime(8) id(8) name(i32 len + bytes) arg_count(i32) args(8 each) text...
  std::size_t at = 24;
  std::int32_t name_len = 0;
  if (!read_i32(data, at, name_len)) return true;  // too short: decode() reports it
  if (name_len < 1 || static_cast<std::size_t>(name_len) > data.size()) return false;
  at += 4 + static_cast<std::size_t>(name_len);
  std::int32_t count = 0;
  if (!read_i32(data, at, count)) return true;
  return count >= 0 && static_cast<std::size_t>(count) * 8 <= data.size() - (at + 4);
}

}  // namespace lcm_detail

}  // namespace cdpr::io
