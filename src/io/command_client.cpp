// Command sending, ack matching, waiting and recording (see the header).
#include "cdpr/io/command_client.hpp"

#include "cdpr/core/atomic_file.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/sim_truth_t.hpp>

namespace cdpr::io {

std::int64_t new_command_id() {
  static std::atomic<std::int64_t> last{0};
  const auto ns = static_cast<std::uint64_t>(monotonic_now_ns());
  const std::uint64_t pid = static_cast<std::uint64_t>(::getpid());
  auto id = static_cast<std::int64_t>(((pid << 32) ^ ns) & 0x7fffffffffffffffULL);
  if (id == 0) id = 1;
  // Two calls within one clock tick (or a wrapped value) must still differ.
  std::int64_t prev = last.load();
  for (;;) {
    const std::int64_t next = id == prev ? (prev == 0x7fffffffffffffffLL ? 1 : prev + 1) : id;
    if (last.compare_exchange_weak(prev, next)) return next;
  }
}

const char* to_string(CommandOutcome o) {
  switch (o) {
    case CommandOutcome::accepted: return "accepted";
    case CommandOutcome::succeeded: return "succeeded";
    case CommandOutcome::refused: return "refused";
    case CommandOutcome::failed: return "failed";
    case CommandOutcome::no_ack: return "no_ack";
    case CommandOutcome::no_completion: return "no_completion";
    case CommandOutcome::daemon_lost: return "daemon_lost";
    case CommandOutcome::interrupted: return "interrupted";
  }
  return "?";
}

int exit_status(CommandOutcome o) {
  switch (o) {
    case CommandOutcome::accepted:
    case CommandOutcome::succeeded: return 0;
    case CommandOutcome::refused:
    case CommandOutcome::failed:
    case CommandOutcome::interrupted: return 1;
    case CommandOutcome::no_ack:
    case CommandOutcome::no_completion:
    case CommandOutcome::daemon_lost: return 3;
  }
  return 1;
}

// ---------------------------------------------------------------------------------------------
// Record CSV

namespace {
// The columns before the simulator's truth existed: such files are still read.
constexpr const char* kHeaderWithoutTruth =
    "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm";
}  // namespace

const char* record_csv_header() {
  return "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm,true_x_mm,true_y_mm";
}

namespace {

void append_num(std::string& out, double v, const char* fmt) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, fmt, v);
  if (n > 0) out.append(buf, static_cast<std::size_t>(std::min(n, static_cast<int>(sizeof buf) - 1)));
}

// An x,y pair of a record row, or two empty fields when the row has none.
// 1e-4 mm: far below what the camera resolves, so the file never limits the error figures.
void append_pair(std::string& out, bool valid, double x, double y) {
  if (!valid) {
    out += ',';
    return;
  }
  append_num(out, x, "%.4f");
  out += ',';
  append_num(out, y, "%.4f");
}

}  // namespace

std::string format_record_csv(std::span<const RecordRow> rows) {
  std::string out = record_csv_header();
  out += '\n';
  for (const RecordRow& r : rows) {
    append_num(out, r.t_s, "%.6f");
    out += ',';
    append_num(out, r.frame_t_s, "%.6f");
    out += r.measured_valid ? ",1," : ",0,";
    append_pair(out, r.measured_valid, r.x_mm, r.y_mm);
    out += ',';
    append_pair(out, r.measured_valid, r.sigma_x_mm, r.sigma_y_mm);
    out += ',';
    append_pair(out, r.planned_valid, r.planned_x_mm, r.planned_y_mm);
    out += ',';
    append_pair(out, r.true_valid, r.true_x_mm, r.true_y_mm);
    out += '\n';
  }
  return out;
}

Result<void> write_record_csv(const std::string& file, std::span<const RecordRow> rows) {
  // Atomically: an interrupted recording never leaves half a CSV under the name asked for.
  return write_file_atomically(file, format_record_csv(rows));
}

namespace {

std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

std::vector<std::string> split_commas(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    out.push_back(trim(line.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start)));
    if (c == std::string_view::npos) return out;
    start = c + 1;
  }
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

}  // namespace

Result<std::vector<RecordRow>> parse_record_csv(const std::string& text, const std::string& name) {
  static const char* kColumns[] = {"t_s",        "frame_t_s",    "measured_valid", "x_mm",
                                   "y_mm",       "sigma_x_mm",   "sigma_y_mm",     "planned_x_mm",
                                   "planned_y_mm", "true_x_mm", "true_y_mm"};
  std::size_t columns = 11;
  std::vector<RecordRow> rows;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header = false;
  auto err = [&](const std::string& what) {
    std::string m = name;
    m.append(":").append(std::to_string(line_no)).append(": ").append(what);
    return fail(m);
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const std::vector<std::string> f = split_commas(line);
    if (!header) {
      if (trim(line) == kHeaderWithoutTruth) {
        columns = 9;
      } else if (trim(line) != record_csv_header()) {
        return err(std::string("expected the header '") + record_csv_header() + "'");
      }
      header = true;
      continue;
    }
    if (f.size() != columns) {
      return err("expected " + std::to_string(columns) + " columns, got " + std::to_string(f.size()));
    }
    RecordRow r;
    auto num = [&](std::size_t col, double& out) -> Result<void> {
      if (!parse_double(f[col], out)) {
        return err(std::string("column ") + kColumns[col] + ": expected a number, got '" + f[col] + "'");
      }
      return {};
    };
    if (auto a = num(0, r.t_s); !a) return std::unexpected(a.error());
    if (auto a = num(1, r.frame_t_s); !a) return std::unexpected(a.error());
    if (f[2] != "0" && f[2] != "1") return err("column measured_valid: expected 0 or 1, got '" + f[2] + "'");
    r.measured_valid = f[2] == "1";
    if (r.measured_valid) {
      for (std::size_t c = 3; c <= 6; ++c) {
        double v = 0;
        if (auto a = num(c, v); !a) return std::unexpected(a.error());
        (c == 3 ? r.x_mm : c == 4 ? r.y_mm : c == 5 ? r.sigma_x_mm : r.sigma_y_mm) = v;
      }
    }
    if (f[7].empty() != f[8].empty()) return err("planned_x_mm and planned_y_mm must both be given or both empty");
    if (!f[7].empty()) {
      if (auto a = num(7, r.planned_x_mm); !a) return std::unexpected(a.error());
      if (auto a = num(8, r.planned_y_mm); !a) return std::unexpected(a.error());
      r.planned_valid = true;
    }
    if (columns == 11) {
      if (f[9].empty() != f[10].empty()) return err("true_x_mm and true_y_mm must both be given or both empty");
      if (!f[9].empty()) {
        if (auto a = num(9, r.true_x_mm); !a) return std::unexpected(a.error());
        if (auto a = num(10, r.true_y_mm); !a) return std::unexpected(a.error());
        r.true_valid = true;
      }
    }
    rows.push_back(r);
  }
  if (!header) {
    line_no = std::max(line_no, 1);
    return err(std::string("empty file: expected the header '") + record_csv_header() + "'");
  }
  return rows;
}

Result<std::vector<RecordRow>> read_record_csv(const std::string& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) return fail("cannot read " + file + ": " + std::strerror(errno));
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_record_csv(ss.str(), file);
}

// ---------------------------------------------------------------------------------------------
// CommandClient

namespace {

cdpr::command_t command_message(const CommandRequest& req, std::int64_t id) {
  cdpr::command_t msg{};
  msg.id = id;
  msg.name = req.name;
  msg.arg_count = static_cast<std::int32_t>(req.args.size());
  msg.args = req.args;
  msg.text = req.text;
  return msg;
}

}  // namespace

struct CommandClient::Shared {
  Clock clock;
  std::int64_t malformed = 0;

  // Telemetry.
  std::optional<cdpr::state_t> state;
  double state_at_s = 0;
  std::optional<cdpr::health_t> health;
  double health_at_s = 0;

  // The command in flight (id 0: none).
  std::int64_t id = 0;
  bool accepted = false;
  bool final = false;
  double accept_at_s = 0;
  std::int64_t daemon_instance = 0;  // instance id of the daemon that accepted (0: unknown)
  std::int64_t other_instance = 0;   // a state from another instance arrived after the accept
  cdpr::command_ack_t last_ack;
  std::vector<RecordRow>* record = nullptr;
  // The simulator's truth (daemon clock), placed into the rows at the end: all of it while
  // recording, else the last second or so (a recording's first frame may be older than its command).
  struct TruthSample {
    std::int64_t utime;
    double x_mm, y_mm;
  };
  std::vector<TruthSample> truth;

  /// Forgets the previous command: `new_id` is in flight now, its telemetry rows go to `rows`.
  void start(std::int64_t new_id, std::vector<RecordRow>* rows) {
    id = new_id;
    accepted = false;
    final = false;
    accept_at_s = 0;
    daemon_instance = other_instance = 0;
    last_ack = cdpr::command_ack_t{};
    record = rows;
  }

  void on_sim_truth(std::span<const std::uint8_t> d) {
    auto m = decode_message<cdpr::sim_truth_t>(d);
    if (!m) {
      ++malformed;
      return;
    }
    if (daemon_instance != 0 && m->instance_id != daemon_instance) return;
    if (!truth.empty() && m->utime <= truth.back().utime) return;  // out of order: keep time sorted
    constexpr std::size_t kKeptIdle = 256;
    if (record == nullptr && truth.size() >= 2 * kKeptIdle) {
      truth.erase(truth.begin(), truth.end() - static_cast<std::ptrdiff_t>(kKeptIdle));
    }
    truth.push_back({m->utime, m->pose.x_mm, m->pose.y_mm});
  }

  /// Each recorded row gets the true pose at its frame's capture time, interpolated between the
  /// two truth samples around it (published with every state, a few ms apart); a frame without
  /// truth within 50 ms on both sides keeps true_valid false.
  void place_truth() {
    if (record == nullptr || truth.size() < 2) return;
    constexpr std::int64_t kMaxGapUs = 50'000;
    for (RecordRow& r : *record) {
      auto after = std::lower_bound(truth.begin(), truth.end(), r.frame_utime,
                                    [](const TruthSample& t, std::int64_t u) { return t.utime < u; });
      if (after == truth.begin() || after == truth.end()) continue;
      const TruthSample& b = *after;
      const TruthSample& a = *(after - 1);
      if (b.utime - a.utime > kMaxGapUs) continue;
      const double f = static_cast<double>(r.frame_utime - a.utime) / static_cast<double>(b.utime - a.utime);
      r.true_valid = true;
      r.true_x_mm = a.x_mm + f * (b.x_mm - a.x_mm);
      r.true_y_mm = a.y_mm + f * (b.y_mm - a.y_mm);
    }
  }

  /// How the command ended, once its final acknowledgement is here.
  CommandOutcome final_outcome() const {
    if (!last_ack.accepted) return CommandOutcome::refused;
    return last_ack.succeeded ? CommandOutcome::succeeded : CommandOutcome::failed;
  }

  /// What the last acknowledgement of the command in flight says, into `reply`.
  void fill_reply(CommandReply& reply) const {
    if (last_ack.id != id) return;
    reply.accepted = last_ack.accepted != 0;
    reply.done = last_ack.done != 0;
    reply.succeeded = last_ack.succeeded != 0;
    reply.reason = last_ack.reason;
    reply.error_mm.assign(last_ack.error_mm.begin(), last_ack.error_mm.end());
    reply.instance_id = last_ack.instance_id;
  }

  void on_ack(std::span<const std::uint8_t> d) {
    auto m = decode_message<cdpr::command_ack_t>(d);
    if (!m) {
      ++malformed;
      return;
    }
    if (id == 0 || m->id != id || final) return;  // someone else's command, or a duplicate
    if (!m->accepted) {
      last_ack = std::move(*m);
      final = true;
      return;
    }
    if (!accepted) {
      accepted = true;
      accept_at_s = clock();
      daemon_instance = m->instance_id;
    }
    if (m->done) {
      last_ack = std::move(*m);
      final = true;
    } else if (last_ack.id != id) {
      last_ack = std::move(*m);  // the first accept ack (a repeated one changes nothing)
    }
  }

  void on_state(std::span<const std::uint8_t> d) {
    auto m = decode_message<cdpr::state_t>(d);
    if (!m) {
      ++malformed;
      return;
    }
    if (accepted && !final && daemon_instance != 0 && m->instance_id != 0 && m->instance_id != daemon_instance) {
      other_instance = m->instance_id;  // a restarted (or second) daemon: not the one running our command
      return;
    }
    state = std::move(*m);
    state_at_s = clock();
  }

  // While waiting for the done ack: why the daemon that accepted cannot finish it, or empty.
  std::string daemon_gone(double now, const CommandWaitOptions& opt) const {
    char buf[200];
    if (other_instance != 0) {
      std::snprintf(buf, sizeof buf,
                    "the daemon restarted (instance %016llx, now %016llx): the command's outcome is unknown",
                    static_cast<unsigned long long>(daemon_instance), static_cast<unsigned long long>(other_instance));
      return buf;
    }
    const double quiet_s = now - std::max(state_at_s, accept_at_s);
    if (quiet_s > opt.daemon_silence_s) {
      std::snprintf(buf, sizeof buf, "the daemon stopped publishing (no CDPR_STATE for %.1f s): the command's outcome is unknown",
                    quiet_s);
      return buf;
    }
    return {};
  }

  void on_health(std::span<const std::uint8_t> d) {
    auto m = decode_message<cdpr::health_t>(d);
    if (!m) {
      ++malformed;
      return;
    }
    health = std::move(*m);
    health_at_s = clock();
  }

  void on_landmarks(std::span<const std::uint8_t> d) {
    if (record == nullptr || !accepted || final) return;
    auto m = decode_message<cdpr::landmarks_t>(d);
    if (!m) {
      ++malformed;
      return;
    }
    RecordRow r;
    r.frame_utime = m->frame_utime;
    r.t_s = clock() - accept_at_s;
    r.frame_t_s = r.t_s - static_cast<double>(m->utime - m->frame_utime) * 1e-6;
    r.measured_valid = m->effector_valid != 0 && std::isfinite(m->effector.x_mm) && std::isfinite(m->effector.y_mm);
    if (r.measured_valid) {
      r.x_mm = m->effector.x_mm;
      r.y_mm = m->effector.y_mm;
      r.sigma_x_mm = m->effector_sigma_mm[0];
      r.sigma_y_mm = m->effector_sigma_mm[1];
    }
    if (state && std::isfinite(state->planned.x_mm) && std::isfinite(state->planned.y_mm)) {
      r.planned_valid = true;
      r.planned_x_mm = state->planned.x_mm;
      r.planned_y_mm = state->planned.y_mm;
    }
    record->push_back(r);
  }
};

CommandClient::CommandClient(Bus& bus, Clock clock, std::shared_ptr<Shared> shared)
    : bus_(bus), clock_(std::move(clock)), shared_(std::move(shared)) {}

CommandClient::~CommandClient() {
  // The bus keeps the handlers (it has no unsubscribe); they must not write into a caller's
  // record vector after this.
  shared_->record = nullptr;
  shared_->id = 0;
}

Result<std::unique_ptr<CommandClient>> CommandClient::create(Bus& bus, Clock clock) {
  auto sh = std::make_shared<Shared>();
  sh->clock = clock;
  std::weak_ptr<Shared> w = sh;
  auto sub = [&bus, w](const char* channel, void (Shared::*fn)(std::span<const std::uint8_t>)) {
    return bus.subscribe(channel, [w, fn](std::string_view, std::span<const std::uint8_t> d) {
      if (auto s = w.lock()) ((*s).*fn)(d);
    });
  };
  for (auto r : {sub(kCommandAckChannel, &Shared::on_ack), sub(kStateChannel, &Shared::on_state),
                 sub(kLandmarksChannel, &Shared::on_landmarks), sub(kHealthChannel, &Shared::on_health),
                 sub(kSimTruthChannel, &Shared::on_sim_truth)}) {
    if (!r) return std::unexpected(r.error());
  }
  return std::unique_ptr<CommandClient>(new CommandClient(bus, std::move(clock), std::move(sh)));
}

std::int64_t CommandClient::malformed_messages() const { return shared_->malformed; }

Result<CommandReply> CommandClient::send(const CommandRequest& req, const CommandWaitOptions& opt, std::int64_t id,
                                         std::vector<RecordRow>* record) {
  Shared& s = *shared_;
  s.start(id != 0 ? id : new_command_id(), record);

  cdpr::command_t msg = command_message(req, s.id);

  CommandReply reply;
  reply.id = s.id;
  reply.name = req.name;
  auto transmit = [&]() -> Result<void> {
    msg.utime = static_cast<std::int64_t>(std::llround(clock_() * 1e6));
    ++reply.transmissions;
    return publish_message(bus_, kCommandChannel, msg, scratch_);
  };

  const double t0 = clock_();
  if (auto r = transmit(); !r) {
    s.record = nullptr;
    return std::unexpected(r.error());
  }
  double last_tx = t0;
  auto done = [&](CommandOutcome o, std::string reason) -> Result<CommandReply> {
    reply.outcome = o;
    reply.elapsed_s = clock_() - t0;
    s.fill_reply(reply);
    if (!reason.empty()) reply.reason = std::move(reason);
    s.place_truth();
    s.record = nullptr;
    s.id = 0;
    return reply;
  };

  for (;;) {
    if (s.final) return done(s.final_outcome(), "");
    const double now = clock_();
    double wait_s = 0;
    if (!s.accepted) {
      const double left = opt.ack_timeout_s - (now - t0);
      if (left <= 0) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "no acknowledgement within %.3g s (%d transmissions): is cdpr-servod running on %s?",
                      opt.ack_timeout_s, reply.transmissions, bus_.url().c_str());
        return done(CommandOutcome::no_ack, buf);
      }
      if (now - last_tx >= opt.retransmit_s) {
        if (auto r = transmit(); !r) {
          s.record = nullptr;
          s.id = 0;
          return std::unexpected(r.error());
        }
        last_tx = now;
      }
      wait_s = std::min(left, opt.retransmit_s - (now - last_tx));
    } else if (!opt.wait_done) {
      // Commands that end at once (stop, estop, clear) often have their done ack queued right
      // behind the accept: take it if it is already here, without waiting.
      if (auto r = bus_.handle(0); !r) return std::unexpected(r.error());
      if (s.final) return done(s.final_outcome(), "");
      return done(CommandOutcome::accepted, "");
    } else {
      const double left = opt.done_timeout_s - (now - s.accept_at_s);
      if (left <= 0) {
        char buf[120];
        std::snprintf(buf, sizeof buf, "accepted, but not done within %.3g s", opt.done_timeout_s);
        return done(CommandOutcome::no_completion, buf);
      }
      if (std::string gone = s.daemon_gone(now, opt); !gone.empty()) return done(CommandOutcome::daemon_lost, gone);
      wait_s = std::min(left, 0.1);
    }
    if (opt.cancel != nullptr && opt.cancel->load(std::memory_order_relaxed)) {
      return done(CommandOutcome::interrupted, "interrupted");
    }
    if (auto r = bus_.handle(std::max(wait_s, 0.0)); !r) {
      s.record = nullptr;
      s.id = 0;
      return std::unexpected(r.error());
    }
  }
}

Result<Telemetry> CommandClient::listen(double timeout_s) {
  Shared& s = *shared_;
  const double t0 = clock_();
  for (;;) {
    const double now = clock_();
    if ((s.state && s.health) || now - t0 >= timeout_s) break;
    if (auto r = bus_.handle(std::min(timeout_s - (now - t0), 0.1)); !r) return std::unexpected(r.error());
  }
  Telemetry t;
  const double now = clock_();
  t.state = s.state;
  t.health = s.health;
  if (s.state) t.state_age_s = now - s.state_at_s;
  if (s.health) t.health_age_s = now - s.health_at_s;
  return t;
}

}  // namespace cdpr::io
