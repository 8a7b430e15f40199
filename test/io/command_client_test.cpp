// CommandClient against a scripted daemon on an in-process bus with simulated time: ack
// matching by id, retransmission with the same id, refusals, failures, timeouts, recording.
// Nothing here sleeps: time advances only when the client waits on the bus.
#include "cdpr/io/command_client.hpp"

#include <gtest/gtest.h>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/sim_truth_t.hpp>

#include <algorithm>
#include <atomic>
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace cdpr::io {
namespace {

// A MemoryBus whose handle(timeout) moves a simulated clock: by the whole timeout when nothing
// was pending (the wait a real bus would do), by 1 ms when something was delivered.
class SimBus final : public Bus {
 public:
  double now_s = 0.0;
  Result<void> publish(std::string_view channel, std::span<const std::uint8_t> data) override {
    return mem.publish(channel, data);
  }
  Result<void> subscribe(const std::string& re, BusHandler h) override { return mem.subscribe(re, std::move(h)); }
  Result<int> handle(double timeout_s) override {
    if (on_wait) on_wait();
    auto n = mem.handle(timeout_s);
    // At least 1 us, as a real wait would: a sub-ulp step would never reach a deadline.
    if (n && *n == 0) now_s += std::max(timeout_s, 1e-6);
    else now_s += 0.001;
    return n;
  }
  const std::string& url() const override { return mem.url(); }
  MemoryBus mem;
  std::function<void()> on_wait;  // runs at every wait: a daemon that publishes as time passes
};

// The daemon side: sees every command_t and answers through `react`.
struct FakeDaemon {
  SimBus& bus;
  std::vector<cdpr::command_t> received;
  std::function<void(FakeDaemon&, const cdpr::command_t&)> react;
  std::vector<std::uint8_t> scratch;

  explicit FakeDaemon(SimBus& b) : bus(b) {
    EXPECT_TRUE(bus.subscribe(kCommandChannel, [this](std::string_view, std::span<const std::uint8_t> d) {
      auto c = decode_message<cdpr::command_t>(d);
      ASSERT_TRUE(c) << c.error().message;
      received.push_back(*c);
      if (react) react(*this, *c);
    }));
  }
  std::int64_t instance = 0x5eed;  // the daemon's instance id in its acks and states
  void ack(std::int64_t id, bool accepted, bool done, bool ok, std::string reason = "", std::vector<double> err = {}) {
    cdpr::command_ack_t a{};
    a.instance_id = instance;
    a.id = id;
    a.name = "x";
    a.accepted = accepted;
    a.done = done;
    a.succeeded = ok;
    a.reason = std::move(reason);
    a.error_count = static_cast<std::int32_t>(err.size());
    a.error_mm = std::move(err);
    ASSERT_TRUE(publish_message(bus, kCommandAckChannel, a, scratch));
  }
  void landmarks(double x, double y, bool valid, std::int64_t age_us) {
    cdpr::landmarks_t m{};
    m.utime = 5'000'000;
    m.frame_utime = 5'000'000 - age_us;
    m.mode = "track";
    m.effector_valid = valid;
    m.effector = {x, y};
    m.effector_sigma_mm[0] = 0.03;
    m.effector_sigma_mm[1] = 0.04;
    ASSERT_TRUE(publish_message(bus, kLandmarksChannel, m, scratch));
  }
  void truth(std::int64_t utime, double x, double y, std::int64_t from_instance = 0) {
    cdpr::sim_truth_t t{};
    t.utime = utime;
    t.instance_id = from_instance != 0 ? from_instance : instance;
    t.pose = {x, y};
    ASSERT_TRUE(publish_message(bus, kSimTruthChannel, t, scratch));
  }
  void state(double px, double py) {
    cdpr::state_t s{};
    s.instance_id = instance;
    s.mode = "moving";
    s.planned = {px, py};
    ASSERT_TRUE(publish_message(bus, kStateChannel, s, scratch));
  }
};

struct Fixture {
  SimBus bus;
  FakeDaemon daemon{bus};
  std::unique_ptr<CommandClient> client;
  Fixture() {
    auto c = CommandClient::create(bus, [this] { return bus.now_s; });
    EXPECT_TRUE(c);
    client = std::move(*c);
  }
};

CommandRequest request(std::string name, std::vector<double> args = {}, std::string text = "") {
  return CommandRequest{std::move(name), std::move(args), std::move(text)};
}

TEST(CommandClient, AcceptedCommandCarriesNameArgsTextAndId) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) { d.ack(c.id, true, false, false); };
  auto r = f.client->send(request("circle", {470, 450, 50}, "/tmp/p.csv"), {}, 4242);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->outcome, CommandOutcome::accepted);
  EXPECT_EQ(exit_status(r->outcome), 0);
  EXPECT_EQ(r->id, 4242);
  EXPECT_TRUE(r->accepted);
  EXPECT_FALSE(r->done);
  EXPECT_EQ(r->transmissions, 1);
  ASSERT_EQ(f.daemon.received.size(), 1u);
  const auto& c = f.daemon.received[0];
  EXPECT_EQ(c.id, 4242);
  EXPECT_EQ(c.name, "circle");
  ASSERT_EQ(c.arg_count, 3);
  EXPECT_EQ(c.args, (std::vector<double>{470, 450, 50}));
  EXPECT_EQ(c.text, "/tmp/p.csv");
}

TEST(CommandClient, RefusalEndsWithTheReason) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) { d.ack(c.id, false, true, false, "outside the workspace"); };
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("goto", {5000, 5000}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::refused);
  EXPECT_EQ(exit_status(r->outcome), 1);
  EXPECT_FALSE(r->accepted);
  EXPECT_EQ(r->reason, "outside the workspace");
  EXPECT_GT(r->id, 0);
}

TEST(CommandClient, WaitReportsFailureAndErrors) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) {
    d.ack(c.id + 1, false, true, false, "someone else's");  // other ids are ignored
    d.ack(c.id, true, false, false);
    d.ack(c.id, true, true, false, "homing did not converge", {3.0, 1.0, 0.5});
  };
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("home"), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::failed);
  EXPECT_EQ(exit_status(r->outcome), 1);
  EXPECT_TRUE(r->accepted);
  EXPECT_TRUE(r->done);
  EXPECT_EQ(r->reason, "homing did not converge");
  EXPECT_EQ(r->error_mm, (std::vector<double>{3.0, 1.0, 0.5}));
}

TEST(CommandClient, BackToBackAcksAreTakenWithoutWaiting) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) {
    d.ack(c.id, true, false, false);
    d.ack(c.id, true, true, true);
  };
  auto r = f.client->send(request("stop"), {});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::succeeded);
  EXPECT_TRUE(r->done);
}

TEST(CommandClient, RetransmitsTheSameIdUntilAcknowledged) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) {
    if (d.received.size() >= 3) d.ack(c.id, true, false, false);  // the first two are "lost"
  };
  CommandWaitOptions o;
  o.retransmit_s = 0.3;
  o.ack_timeout_s = 5;
  auto r = f.client->send(request("home"), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::accepted);
  EXPECT_EQ(r->transmissions, 3);
  ASSERT_EQ(f.daemon.received.size(), 3u);
  for (const auto& c : f.daemon.received) EXPECT_EQ(c.id, r->id);
  EXPECT_GE(r->elapsed_s, 0.6 - 1e-9);
  EXPECT_LT(r->elapsed_s, 1.0);
}

TEST(CommandClient, NoDaemonTimesOutAfterRetransmitting) {
  Fixture f;  // the fake daemon hears but never answers
  CommandWaitOptions o;
  o.ack_timeout_s = 1.0;
  o.retransmit_s = 0.3;
  auto r = f.client->send(request("home"), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::no_ack);
  EXPECT_EQ(exit_status(r->outcome), 3);
  EXPECT_EQ(r->transmissions, 4);  // at 0, 0.3, 0.6, 0.9 s
  EXPECT_NEAR(r->elapsed_s, 1.0, 0.01);
  EXPECT_NE(r->reason.find("no acknowledgement"), std::string::npos);
}

TEST(CommandClient, AcceptedButNeverDoneTimesOut) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) { d.ack(c.id, true, false, false); };
  CommandWaitOptions o;
  o.wait_done = true;
  o.done_timeout_s = 2.0;
  auto r = f.client->send(request("circle", {470, 450, 50}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::no_completion);
  EXPECT_EQ(exit_status(r->outcome), 3);
  EXPECT_TRUE(r->accepted);
  EXPECT_FALSE(r->done);
}

TEST(CommandClient, DaemonThatStopsPublishingIsLostWithinTwoSeconds) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) { d.ack(c.id, true, false, false); };
  CommandWaitOptions o;
  o.wait_done = true;  // done_timeout_s stays 600 s: the silence must end the wait, not the timeout
  auto r = f.client->send(request("circle", {470, 450, 50}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::daemon_lost);
  EXPECT_EQ(exit_status(r->outcome), 3);
  EXPECT_GT(r->elapsed_s, 2.0);
  EXPECT_LT(r->elapsed_s, 2.3);
  EXPECT_NE(r->reason.find("stopped publishing"), std::string::npos) << r->reason;
}

TEST(CommandClient, StatesFromTheAcceptingDaemonKeepTheWaitGoing) {
  Fixture f;
  std::int64_t id = 0;
  f.daemon.react = [&](FakeDaemon& d, const cdpr::command_t& c) {
    id = c.id;
    d.ack(c.id, true, false, false);
  };
  f.bus.on_wait = [&] {
    if (id == 0) return;
    if (f.bus.now_s < 6.0) return f.daemon.state(470, 450);  // 6 s of a long command
    f.daemon.ack(id, true, true, true);
    id = 0;
  };
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("circle", {470, 450, 50}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::succeeded) << r->reason;
  EXPECT_GT(r->elapsed_s, 5.9);
}

TEST(CommandClient, RestartedDaemonIsNoticedByItsNewInstanceId) {
  Fixture f;
  bool accepted = false;
  f.daemon.react = [&](FakeDaemon& d, const cdpr::command_t& c) {
    d.ack(c.id, true, false, false);
    accepted = true;
  };
  f.bus.on_wait = [&] {
    if (!accepted) return;
    f.daemon.instance = f.bus.now_s < 1.0 ? 0x5eed : 0xbeef;  // restarted after 1 s, still publishing
    f.daemon.state(470, 450);
  };
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("circle", {470, 450, 50}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::daemon_lost);
  EXPECT_LT(r->elapsed_s, 1.3);
  EXPECT_NE(r->reason.find("restarted"), std::string::npos) << r->reason;
  EXPECT_NE(r->reason.find("beef"), std::string::npos) << r->reason;
}

TEST(CommandClient, CancelEndsTheWait) {
  Fixture f;
  std::atomic<bool> cancel{false};
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) { d.ack(c.id, true, false, false); };
  f.bus.on_wait = [&] {
    f.daemon.state(470, 450);
    if (f.bus.now_s > 0.5) cancel = true;
  };
  CommandWaitOptions o;
  o.wait_done = true;
  o.cancel = &cancel;
  auto r = f.client->send(request("circle", {470, 450, 50}), o);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::interrupted);
  EXPECT_EQ(exit_status(r->outcome), 1);
  EXPECT_TRUE(r->accepted);
  EXPECT_LT(r->elapsed_s, 0.8);
}

TEST(CommandClient, RecordsLandmarksBetweenAcceptAndDoneWithTheLatestPlan) {
  Fixture f;
  int phase = 0;
  f.daemon.react = [&](FakeDaemon&, const cdpr::command_t&) { phase = 1; };
  // Drive the daemon from the bus: each time the client waits, the next step is published.
  std::int64_t id = 0;
  ASSERT_TRUE(f.bus.subscribe(kCommandChannel, [&](std::string_view, std::span<const std::uint8_t> d) {
    id = decode_message<cdpr::command_t>(d)->id;
    f.daemon.landmarks(1, 1, true, 0);  // before the accept: not recorded
    f.daemon.ack(id, true, false, false);
    f.daemon.landmarks(520.1, 450, true, 40'000);  // no state yet: planned empty
    f.daemon.state(520, 450);
    f.daemon.landmarks(470, 400.2, true, 33'000);
    f.daemon.landmarks(0, 0, false, 33'000);
    f.daemon.ack(id, true, true, true);
    f.daemon.landmarks(2, 2, true, 0);  // after done: not recorded
  }));
  std::vector<RecordRow> rows;
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("circle", {470, 450, 50}), o, 0, &rows);
  ASSERT_TRUE(r);
  EXPECT_EQ(phase, 1);
  EXPECT_EQ(r->outcome, CommandOutcome::succeeded);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_TRUE(rows[0].measured_valid);
  EXPECT_DOUBLE_EQ(rows[0].x_mm, 520.1);
  EXPECT_FALSE(rows[0].planned_valid);
  EXPECT_NEAR(rows[0].t_s - rows[0].frame_t_s, 0.040, 1e-9);
  EXPECT_DOUBLE_EQ(rows[0].sigma_y_mm, 0.04);
  EXPECT_TRUE(rows[1].planned_valid);
  EXPECT_DOUBLE_EQ(rows[1].planned_x_mm, 520);
  EXPECT_DOUBLE_EQ(rows[1].y_mm, 400.2);
  EXPECT_FALSE(rows[2].measured_valid);
  for (const auto& row : rows) EXPECT_GE(row.t_s, 0);
}

TEST(CommandClient, RecordedFramesGetTheSimulatorsTruthAtTheirCaptureTime) {
  Fixture f;
  ASSERT_TRUE(f.bus.subscribe(kCommandChannel, [&](std::string_view, std::span<const std::uint8_t> d) {
    const std::int64_t id = decode_message<cdpr::command_t>(d)->id;
    f.daemon.ack(id, true, false, false);
    f.daemon.truth(4'960'000, 500, 400);
    f.daemon.truth(4'965'000, 777, 777, 0x0bad);  // another daemon's truth: ignored
    f.daemon.truth(4'970'000, 510, 404);
    f.daemon.landmarks(505.2, 402.1, true, 35'000);  // frame at 4.965 s: halfway
    f.daemon.landmarks(520, 420, true, 0);           // frame at 5.000 s: after the last truth
    f.daemon.truth(5'100'000, 530, 410);             // 130 ms later: too far to interpolate
    f.daemon.ack(id, true, true, true);
  }));
  std::vector<RecordRow> rows;
  CommandWaitOptions o;
  o.wait_done = true;
  auto r = f.client->send(request("circle", {470, 450, 50}), o, 0, &rows);
  ASSERT_TRUE(r);
  ASSERT_EQ(rows.size(), 2u);
  ASSERT_TRUE(rows[0].true_valid);
  EXPECT_NEAR(rows[0].true_x_mm, 505, 1e-9);
  EXPECT_NEAR(rows[0].true_y_mm, 402, 1e-9);
  EXPECT_FALSE(rows[1].true_valid);
}

TEST(CommandClient, MalformedRepliesAreCountedAndIgnored) {
  Fixture f;
  f.daemon.react = [](FakeDaemon& d, const cdpr::command_t& c) {
    const std::uint8_t junk[] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    ASSERT_TRUE(d.bus.publish(kCommandAckChannel, junk));
    ASSERT_TRUE(d.bus.publish(kStateChannel, junk));
    d.ack(c.id, true, false, false);
  };
  auto r = f.client->send(request("home"), {});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->outcome, CommandOutcome::accepted);
  EXPECT_EQ(f.client->malformed_messages(), 2);
}

TEST(CommandClient, ListenReturnsLatestStateAndHealthOrNothing) {
  Fixture f;
  auto none = f.client->listen(0.5);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->state);
  EXPECT_FALSE(none->health);
  f.daemon.state(1, 2);
  f.daemon.state(3, 4);
  cdpr::health_t h{};
  h.camera_status = "ok";
  h.link_status = "ok";
  ASSERT_TRUE(publish_message(f.bus, kHealthChannel, h, f.daemon.scratch));
  auto t = f.client->listen(2.0);
  ASSERT_TRUE(t);
  ASSERT_TRUE(t->state);
  EXPECT_DOUBLE_EQ(t->state->planned.x_mm, 3);
  ASSERT_TRUE(t->health);
  EXPECT_EQ(t->health->camera_status, "ok");
}

TEST(CommandClient, FailingBusIsAnError) {
  Fixture f;
  f.bus.mem.fail_next_publish("network down");
  auto r = f.client->send(request("home"), {});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "network down");
}

TEST(CommandId, PositiveAndUniquePerCall) {
  std::set<std::int64_t> ids;
  for (int i = 0; i < 20000; ++i) {
    const std::int64_t id = new_command_id();
    ASSERT_GT(id, 0);
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 20000u);
}

TEST(RecordCsv, RoundTripsAndLeavesInvalidFieldsEmpty) {
  std::vector<RecordRow> rows(3);
  rows[0] = {0.1, 0.067, true, 520.1234, 450.5, 0.03, 0.04, true, 520, 450};
  rows[1] = {0.2, 0.167, false, 0, 0, 0, 0, true, 519.9, 451};
  rows[2] = {0.3, 0.267, true, 519.5, 452, 0.03, 0.04, false, 0, 0};
  const std::string csv = format_record_csv(rows);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), record_csv_header());
  EXPECT_NE(csv.find("\n0.200000,0.167000,0,,,,,519.9000,451.0000,,\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",0.0400,,,,\n"), std::string::npos) << csv;
  auto back = parse_record_csv(csv, "rec.csv");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), 3u);
  EXPECT_DOUBLE_EQ((*back)[0].x_mm, 520.1234);
  EXPECT_TRUE((*back)[0].planned_valid);
  EXPECT_FALSE((*back)[1].measured_valid);
  EXPECT_DOUBLE_EQ((*back)[1].planned_y_mm, 451);
  EXPECT_FALSE((*back)[2].planned_valid);
  EXPECT_DOUBLE_EQ((*back)[2].frame_t_s, 0.267);
  EXPECT_FALSE((*back)[0].true_valid);
}

TEST(RecordCsv, TruePosesRoundTripAndOldFilesWithoutThemAreRead) {
  std::vector<RecordRow> rows(1);
  rows[0] = {0.1, 0.067, true, 520.1234, 450.5, 0.03, 0.04, true, 520, 450, true, 520.05, 450.25};
  const std::string csv = format_record_csv(rows);
  EXPECT_NE(csv.find(",520.0000,450.0000,520.0500,450.2500\n"), std::string::npos) << csv;
  auto back = parse_record_csv(csv, "rec.csv");
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_TRUE((*back)[0].true_valid);
  EXPECT_DOUBLE_EQ((*back)[0].true_x_mm, 520.05);
  EXPECT_DOUBLE_EQ((*back)[0].true_y_mm, 450.25);

  const std::string old_file =
      "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm\n"
      "0.1,0.067,1,520.1,450.5,0.03,0.04,520,450\n";
  auto old_rows = parse_record_csv(old_file, "old.csv");
  ASSERT_TRUE(old_rows) << old_rows.error().message;
  ASSERT_EQ(old_rows->size(), 1u);
  EXPECT_DOUBLE_EQ((*old_rows)[0].x_mm, 520.1);
  EXPECT_FALSE((*old_rows)[0].true_valid);
  auto short_row = parse_record_csv(old_file + "0.1,0.067,1,520.1,450.5,0.03,0.04,520,450,1,2\n", "old.csv");
  ASSERT_FALSE(short_row);
  EXPECT_EQ(short_row.error().message, "old.csv:3: expected 9 columns, got 11");
}

TEST(RecordCsv, BadInputIsOneLineNamingFileLineAndColumn) {
  const std::string h = std::string(record_csv_header()) + "\n";
  struct Case {
    std::string text, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"", "rec.csv:1: empty file"},
           {"x_mm,y_mm\n1,2\n", "rec.csv:1: expected the header"},
           {h + "0.1,0.1,1,abc,2,0.1,0.1,,,,\n", "rec.csv:2: column x_mm: expected a number, got 'abc'"},
           {h + "\n0.1,0.1,2,1,2,0.1,0.1,,,,\n", "rec.csv:3: column measured_valid: expected 0 or 1"},
           {h + "0.1,0.1,1,1,2\n", "rec.csv:2: expected 11 columns, got 5"},
           {h + "0.1,0.1,1,1,2,0.1,0.1,5,,,\n", "rec.csv:2: planned_x_mm and planned_y_mm"},
           {h + "0.1,0.1,1,1,2,0.1,0.1,5,6,,7\n", "rec.csv:2: true_x_mm and true_y_mm"},
           {h + "0.1,0.1,1,1,2,0.1,0.1,5,6,x,7\n", "rec.csv:2: column true_x_mm: expected a number, got 'x'"},
           {h + "0.1,nan,1,1,2,0.1,0.1,,,,\n", "rec.csv:2: column frame_t_s"},
       }) {
    auto r = parse_record_csv(c.text, "rec.csv");
    ASSERT_FALSE(r) << c.text;
    EXPECT_EQ(r.error().message.rfind(c.expect, 0), 0u) << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  }
  auto missing = read_record_csv("/nonexistent/rec.csv");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("/nonexistent/rec.csv"), std::string::npos);
}

}  // namespace
}  // namespace cdpr::io
