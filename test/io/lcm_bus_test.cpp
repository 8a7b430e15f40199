#include "cdpr/io/lcm_bus.hpp"

#include <gtest/gtest.h>

#include <cdpr/command_ack_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/calibration_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/image_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/state_t.hpp>

#include <chrono>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace cdpr::io {
namespace {

cdpr::state_t sample_state() {
  cdpr::state_t s;
  s.utime = 123456789;
  s.sequence = 42;
  s.mode = "moving";
  s.fault = "";
  s.commanded = {470.5, 450.25};
  s.planned = {470.0, 450.0};
  s.measured = {470.4, 450.3};
  s.measured_valid = true;
  s.measured_sigma_mm[0] = 0.05;
  s.measured_sigma_mm[1] = 0.06;
  s.measurement_age_s = 0.045;
  s.correction = {0.5, 0.25};
  s.cable_count = 4;
  s.cable_length_mm = {650.1, 650.2, 650.3, 650.4};
  s.target_steps = {1000, -2000, 3000, -4000};
  s.reported_steps = {999, -1999, 2999, -3999};
  s.reported_valid = true;
  s.loop_time_s = 0.0001;
  return s;
}

cdpr::command_t sample_command() {
  cdpr::command_t c;
  c.utime = 1;
  c.id = 77;
  c.name = "circle";
  c.arg_count = 3;
  c.args = {470, 450, 50};
  c.text = "";
  return c;
}

std::vector<std::uint8_t> encode(const auto& msg) {
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

TEST(LcmUrl, CommandLineThenEnvironmentThenConfig) {
  EXPECT_EQ(select_lcm_url("memq://", "udpm://1.2.3.4:5", "udpm://cfg"), "memq://");
  EXPECT_EQ(select_lcm_url("", "udpm://239.255.76.67:7668?ttl=0", "udpm://cfg"), "udpm://239.255.76.67:7668?ttl=0");
  EXPECT_EQ(select_lcm_url("", "", "udpm://cfg"), "udpm://cfg");  // set but empty = not set
  EXPECT_EQ(select_lcm_url("", nullptr, "udpm://cfg"), "udpm://cfg");
}

TEST(LcmMessages, StateRoundTripsFieldByField) {
  const auto buf = encode(sample_state());
  auto d = decode_message<cdpr::state_t>(buf);
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->mode, "moving");
  EXPECT_EQ(d->cable_count, 4);
  EXPECT_EQ(d->target_steps[3], -4000);
  EXPECT_DOUBLE_EQ(d->cable_length_mm[2], 650.3);
  EXPECT_DOUBLE_EQ(d->commanded.x_mm, 470.5);
  EXPECT_DOUBLE_EQ(d->measured_sigma_mm[1], 0.06);
}

TEST(LcmMessages, MalformedMessagesAreErrorsNotCrashes) {
  const auto good = encode(sample_command());
  ASSERT_TRUE(decode_message<cdpr::command_t>(good));

  // Truncated at every length.
  for (std::size_t n = 0; n < good.size(); ++n) {
    auto r = decode_message<cdpr::command_t>(std::span(good.data(), n));
    EXPECT_FALSE(r) << "truncated to " << n;
  }
  // Wrong type: a state_t is not a command_t (fingerprint).
  auto wrong = decode_message<cdpr::command_t>(encode(sample_state()));
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("command_t"), std::string::npos);
  EXPECT_NE(wrong.error().message.find("wrong message type"), std::string::npos) << wrong.error().message;
  // Trailing bytes.
  auto longer = good;
  longer.push_back(0);
  EXPECT_FALSE(decode_message<cdpr::command_t>(longer));

  // A huge array count must not allocate gigabytes: arg_count sits after hash, utime, id, name.
  const std::size_t count_at = 8 + 8 + 8 + 4 + std::strlen("circle") + 1;
  for (std::uint32_t bad : {0x7fffffffu, 0x80000000u, 0xffffffffu, 1000u}) {
    auto m = good;
    m[count_at] = static_cast<std::uint8_t>(bad >> 24);
    m[count_at + 1] = static_cast<std::uint8_t>(bad >> 16);
    m[count_at + 2] = static_cast<std::uint8_t>(bad >> 8);
    m[count_at + 3] = static_cast<std::uint8_t>(bad);
    auto r = decode_message<cdpr::command_t>(m);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("malformed"), std::string::npos);
  }
  // Corrupt string lengths (0, negative, too long).
  const auto ack = encode(cdpr::command_ack_t{1, 0x5eed, 2, "home", true, false, false, "x", 0, {}});
  const std::size_t name_at = 8 + 8 + 8 + 8;  // hash, utime, instance_id, id
  for (std::uint32_t bad : {0u, 0xfffffffbu, 0x7fffffffu}) {
    auto m = ack;
    for (int i = 0; i < 4; ++i) m[name_at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(bad >> (24 - 8 * i));
    EXPECT_FALSE(decode_message<cdpr::command_ack_t>(m)) << bad;
  }
  // Random bytes, and random corruption of a valid message (seeded).
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 2000; ++i) {
    std::vector<std::uint8_t> g(static_cast<std::size_t>(rng() % 200));
    for (auto& b : g) b = static_cast<std::uint8_t>(byte(rng));
    (void)decode_message<cdpr::command_t>(g);
    (void)decode_message<cdpr::health_t>(g);
    auto m = good;
    m[8 + rng() % (m.size() - 8)] = static_cast<std::uint8_t>(byte(rng));
    (void)decode_message<cdpr::command_t>(m);
  }
}

// Overwrites the big-endian i32 at `at`.
std::vector<std::uint8_t> with_i32(std::vector<std::uint8_t> m, std::size_t at, std::uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) m[at + i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
  return m;
}

// Every type the tools receive: a corrupt array count is a "malformed" error, never a huge
// allocation. The count's offset is found from the end of the message (the fields after it have
// fixed sizes), so the test does not repeat the walk it checks.
template <class Msg>
void expect_count_checked(const Msg& good_msg, std::size_t count_from_end, const char* what) {
  const auto good = encode(good_msg);
  ASSERT_TRUE(decode_message<Msg>(good)) << what;
  const std::size_t at = good.size() - count_from_end - 4;
  for (std::uint32_t bad : {0x7fffffffu, 0x10000000u, 0x80000000u, 0xffffffffu, 100000u}) {
    auto r = decode_message<Msg>(with_i32(good, at, bad));
    ASSERT_FALSE(r) << what << " count " << bad;
    // Caught by the pre-check, not by the decoder after allocating (its error says "N bytes").
    EXPECT_NE(r.error().message.find("bad array count"), std::string::npos) << what << ": " << r.error().message;
  }
  // Random corruption anywhere (seeded): an error or a message, never a crash or a huge vector.
  std::mt19937 rng(3);
  for (int i = 0; i < 3000; ++i) {
    auto m = good;
    for (int k = 0; k < 3; ++k) m[8 + rng() % (m.size() - 8)] = static_cast<std::uint8_t>(rng());
    auto r = decode_message<Msg>(m);
    if (r) {
      EXPECT_LE(r->getEncodedSize(), static_cast<int>(m.size()));
    }
  }
}

// Found by fuzzing the daemon's command decode: the generated decoders check a string length only
// against what is left, so INT32_MIN passed and wrapped to a 2 GB copy out of the packet. Every
// string of the received types is checked, also those after an array.
TEST(LcmMessages, NegativeStringLengthsAfterAnArrayAreErrors) {
  cdpr::command_t cmd{1, 2, "path", 2, {1.0, 2.0}, "f.csv"};
  const auto c = encode(cmd);
  for (std::uint32_t bad : {0x80000000u, 0xffffffffu, 0u}) {
    auto r = decode_message<cdpr::command_t>(with_i32(c, c.size() - 4 - 6, bad));  // text
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("string length"), std::string::npos) << r.error().message;
  }
  cdpr::landmarks_t lm{};
  lm.mode = "track";
  lm.count = 1;
  lm.landmarks.resize(1);
  lm.landmarks[0].name = "effector";
  const auto l = encode(lm);
  EXPECT_FALSE(decode_message<cdpr::landmarks_t>(with_i32(l, 8 + 24 + 4 + 6 + 8 + 4, 0x80000000u)));  // its name
  cdpr::health_t h{};
  h.thread_count = 1;
  h.threads.resize(1);
  h.threads[0].name = "control";
  const auto e = encode(h);
  EXPECT_FALSE(decode_message<cdpr::health_t>(with_i32(e, 8 + 80 + 4, 0x80000000u)));  // the thread's name
  EXPECT_FALSE(decode_message<cdpr::health_t>(with_i32(e, 8 + 80 + 4 + 4 + 8 + 56, 0x80000000u)));  // camera_status
}

TEST(LcmMessages, CorruptCountsOfReceivedTypesAreErrors) {
  cdpr::command_ack_t ack{5, 0x5eed, 6, "home", true, true, true, "", 3, {0.5, 0.2, 0.05}};
  expect_count_checked(ack, 3 * 8, "command_ack_t");

  // 4 cables; after the count: 3 arrays, reported_valid, board, board_valid, loop_time_s
  const cdpr::state_t st = sample_state();
  expect_count_checked(st, 4 * 3 * 8 + 1 + 16 + 1 + 8, "state_t");

  cdpr::landmarks_t lm;
  lm.utime = 10;
  lm.frame_utime = 9;
  lm.frame_sequence = 3;
  lm.mode = "track";
  lm.vision_time_s = 0.001;
  lm.count = 2;
  lm.landmarks.resize(2);
  lm.landmarks[0].name = "pulley_ul";
  lm.landmarks[1].name = "effector";
  lm.effector_valid = true;
  lm.effector = {470.1, 450.2};
  std::size_t after = 1 + 16 + 16 + 16;  // effector_valid, effector, sigma, center_px
  for (const auto& l : lm.landmarks) after += 4 + l.name.size() + 1 + 8 + 16 + 64;
  expect_count_checked(lm, after, "landmarks_t");

  cdpr::health_t h{};
  h.thread_count = 1;
  h.threads.resize(1);
  h.threads[0].name = "control";
  h.camera_status = "ok";
  h.link_status = "ok";
  h.drift_status = "fine";
  // ... camera_reopens, link_reconnects; latency_frames, 15 stage figures, 6 more, frames_partial,
  // drift_status
  expect_count_checked(h, (4 + 8 + 56) + (4 + 3) + (4 + 3) + 16 + 4 + 15 * 8 + 6 * 8 + 8 + (4 + 5), "health_t");

  cdpr::calibration_t c{};
  c.source = "calibrated";
  c.cable_count = 4;
  c.anchors.resize(4);
  c.anchor_sigma_mm.assign(4, std::vector<double>(2, 0.0));
  c.effective_diameter_mm.resize(4);
  c.effective_diameter_sigma_mm.resize(4);
  c.length_at_zero_steps_mm.resize(4);
  expect_count_checked(c, 4 * 56 + 8 + 4 + 4, "calibration_t");

  cdpr::image_t im{};
  im.step = 3;
  im.size = 64;
  im.jpeg.assign(64, 0xab);
  expect_count_checked(im, 64, "image_t");  // the JPEG's bytes follow the count
}

TEST(LcmMessages, EmptyArraysAndLongValidArraysDecode) {
  cdpr::command_ack_t ack{5, 0x5eed, 6, "stop", true, true, true, "", 0, {}};
  ASSERT_TRUE(decode_message<cdpr::command_ack_t>(encode(ack)));
  ack.error_count = 1000;
  ack.error_mm.assign(1000, 0.25);
  auto r = decode_message<cdpr::command_ack_t>(encode(ack));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->error_mm.size(), 1000u);
  cdpr::state_t st = sample_state();
  st.cable_count = 0;
  st.cable_length_mm.clear();
  st.target_steps.clear();
  st.reported_steps.clear();
  ASSERT_TRUE(decode_message<cdpr::state_t>(encode(st)));
}

TEST(MemoryBus, DeliversToMatchingSubscribersAndRecords) {
  MemoryBus bus;
  int state = 0, all = 0;
  ASSERT_TRUE(bus.subscribe("CDPR_STATE", [&](std::string_view ch, std::span<const std::uint8_t> d) {
    EXPECT_EQ(ch, "CDPR_STATE");
    EXPECT_TRUE(decode_message<cdpr::state_t>(d));
    ++state;
  }));
  ASSERT_TRUE(bus.subscribe("CDPR_.*", [&](std::string_view, std::span<const std::uint8_t>) { ++all; }));
  EXPECT_FALSE(bus.subscribe("(", [](std::string_view, std::span<const std::uint8_t>) {}));
  std::vector<std::uint8_t> scratch;
  ASSERT_TRUE(publish_message(bus, "CDPR_STATE", sample_state(), scratch));
  ASSERT_TRUE(publish_message(bus, "CDPR_COMMAND", sample_command(), scratch));
  ASSERT_TRUE(publish_message(bus, "OTHER", sample_command(), scratch));
  auto n = bus.handle(0);
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 3);
  EXPECT_EQ(state, 1);
  EXPECT_EQ(all, 2);
  EXPECT_EQ(bus.published().size(), 3u);
  bus.fail_next_publish("link down");
  auto f = publish_message(bus, "CDPR_STATE", sample_state(), scratch);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().message, "link down");
}

// Sends through real LCM and receives it back through the same provider.
void round_trip(const std::string& url) {
  auto bus = open_lcm_bus(url);
  ASSERT_TRUE(bus) << bus.error().message;
  std::vector<cdpr::state_t> got;
  ASSERT_TRUE((*bus)->subscribe("CDPR_TEST_STATE", [&](std::string_view, std::span<const std::uint8_t> d) {
    auto m = decode_message<cdpr::state_t>(d);
    ASSERT_TRUE(m) << m.error().message;
    got.push_back(*m);
  }));
  std::vector<std::uint8_t> scratch;
  cdpr::state_t s = sample_state();
  for (int i = 0; i < 5; ++i) {
    s.sequence = i;
    ASSERT_TRUE(publish_message(**bus, "CDPR_TEST_STATE", s, scratch));
  }
  // Bounded wait for delivery: the assertion is on content, the deadline only prevents a hang.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.size() < 5 && std::chrono::steady_clock::now() < deadline) {
    ASSERT_TRUE((*bus)->handle(0.2));
  }
  ASSERT_EQ(got.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)].sequence, i);
  EXPECT_EQ(got[4].mode, "moving");
  EXPECT_EQ(got[4].reported_steps[1], -1999);
}

TEST(LcmBus, RoundTripMemq) { round_trip("memq://"); }

TEST(LcmBus, RoundTripUdpmLoopbackTtl0) {
  // Own port so concurrent test runs and a running daemon on the default port do not mix.
  round_trip("udpm://239.255.76.67:7613?ttl=0");
}

TEST(LcmBus, BadUrlIsAnError) {
  auto bus = open_lcm_bus("nosuchprovider://x");
  ASSERT_FALSE(bus);
  EXPECT_NE(bus.error().message.find("nosuchprovider://x"), std::string::npos);
}

}  // namespace
}  // namespace cdpr::io
