// Camera faults on cue, through the daemon's recovery path (ReopeningSource around the real
// V4l2Camera, both on the emulated camera's virtual clock): each ends in a counted, reported
// error and a reopen with back-off, never a crash or a hang (every loop here is bounded).
#include <gtest/gtest.h>

#include <cmath>

#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::Fault;
using fake_uvc::FakeUvc;

struct Outcome {
  int frames = 0;
  std::vector<std::string> errors;      // in order
  std::vector<std::uint64_t> sequence;  // of each frame
  std::vector<double> frame_s;          // camera time of each frame
};

class Recovering {
 public:
  explicit Recovering(FakeUvc& cam, io::V4l2Options o = options(320, 240, 30))
      : cam_(cam),
        src_(
            [o]() -> Result<std::unique_ptr<io::FrameSource>> {
              auto c = io::V4l2Camera::open(o);
              if (!c) return fail(c.error().message);
              return std::unique_ptr<io::FrameSource>(std::move(*c));
            },
            io::Backoff(0.5, 2.0, 10.0), 2.0,
            {[&cam] { return static_cast<double>(cam.now_ns()) * 1e-9; },
             [&cam](double s) { cam.advance_ns(static_cast<std::int64_t>(std::ceil(s * 1e9))); }}) {}

  /// Grabs (0.1 s timeouts, as the daemon's capture thread) for `seconds` of camera time.
  Outcome run_for(double seconds) {
    Outcome r;
    const std::int64_t end = cam_.now_ns() + static_cast<std::int64_t>(seconds * 1e9);
    for (int guard = 0; cam_.now_ns() < end && guard < 100'000; ++guard) {
      auto g = src_.grab(buf_, 0.1);
      if (!g) {
        r.errors.push_back(g.error().message);
        statuses.push_back(io::to_string(src_.status()));
      } else if (*g == io::GrabStatus::frame) {
        ++r.frames;
        r.sequence.push_back(buf_.sequence);
        r.frame_s.push_back(static_cast<double>(buf_.capture_ns) * 1e-9);
      }
    }
    return r;
  }
  io::ReopeningSource& source() { return src_; }
  std::vector<std::string> statuses;

 private:
  FakeUvc& cam_;
  io::ReopeningSource src_;
  io::FrameBuffer buf_{640, 480};
};

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(UvcFaults, UnplugAndReplugEndsInAReopenWithBackoff) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 10, .fault = Fault::unplug, .seconds = 3.0});  // back 3 s later
  Recovering rec(cam);
  const Outcome r = rec.run_for(6.0);
  ASSERT_GE(r.errors.size(), 3u);
  EXPECT_TRUE(contains(r.errors[0], "camera stopped (disconnected?)")) << r.errors[0];
  // While unplugged the node is gone: attempts after 0.5 s, then 1 s, then 2 s (the replug at
  // 3 s is found by the attempt at 3.5 s).
  EXPECT_EQ(r.errors[1], "/dev/video-fake0: No such file or directory");
  EXPECT_EQ(r.errors[2], "/dev/video-fake0: No such file or directory");
  EXPECT_EQ(r.errors.size(), 3u);
  EXPECT_TRUE(contains(rec.statuses[0], "reopening in 0.5 s: /dev/video-fake0: camera stopped"));
  EXPECT_TRUE(contains(rec.statuses[2], "reopening in 2.0 s"));
  EXPECT_EQ(rec.source().reopens(), 1u);
  EXPECT_EQ(io::to_string(rec.source().status()), "ok");
  // Frames 0..9, then the new stream numbered from 0 again, 3.5 s after the unplug.
  ASSERT_GT(r.frames, 10);
  EXPECT_EQ(r.sequence[9], 9u);
  EXPECT_EQ(r.sequence[10], 0u);
  EXPECT_NEAR(r.frame_s[10] - r.frame_s[9], 1.0 / 30 + 3.5 + 1.0 / 30, 0.11);
  EXPECT_EQ(rec.source().frames_lost(), 0u);
  // The dead camera was closed and unmapped: only the new one is open.
  EXPECT_EQ(cam.stats().open_fds, 1);
  EXPECT_EQ(cam.stats().live_mappings, static_cast<int>(cam.stats().buffers));
}

TEST(UvcFaults, EioReopens) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 5, .fault = Fault::eio});
  Recovering rec(cam);
  const Outcome r = rec.run_for(2.0);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0], "/dev/video-fake0: VIDIOC_DQBUF: Input/output error");
  EXPECT_EQ(rec.source().reopens(), 1u);
  EXPECT_EQ(cam.stats().opens, 2u);
  EXPECT_GT(r.frames, 40);  // 2 s at 30 fps less the 0.5 s back-off
}

TEST(UvcFaults, StallIsAFailureAfterTheFrameTimeout) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 5, .fault = Fault::stall, .seconds = 60.0});
  Recovering rec(cam);
  const Outcome r = rec.run_for(4.0);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_TRUE(contains(r.errors[0], ": no frame for 2.")) << r.errors[0];
  EXPECT_EQ(rec.source().reopens(), 1u);
  // The restarted stream runs again (a hung camera recovers on STREAMON).
  ASSERT_GT(r.frames, 10);
  EXPECT_EQ(r.sequence[5], 0u);
}

TEST(UvcFaults, HalvedFrameRateIsNoFault) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 30, .fault = Fault::halve_rate});
  Recovering rec(cam);
  const Outcome r = rec.run_for(3.0);
  EXPECT_TRUE(r.errors.empty());
  EXPECT_EQ(rec.source().reopens(), 0u);
  ASSERT_GT(r.frames, 40);
  EXPECT_NEAR(r.frame_s[29] - r.frame_s[28], 1.0 / 30, 1e-5);
  EXPECT_NEAR(r.frame_s[31] - r.frame_s[30], 2.0 / 30, 1e-5);  // 15 fps in low light
  EXPECT_EQ(rec.source().frames_lost(), 0u);  // fewer frames, none lost
  EXPECT_NEAR(r.frames, 31 + 30, 1);  // 1 s at 30 fps, then 2 s at 15
}

TEST(UvcFaults, LostFramesAddUpAcrossReopens) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 3, .fault = Fault::drop, .count = 4});
  cam.cue({.at_sequence = 20, .fault = Fault::eio});
  Recovering rec(cam);
  rec.run_for(1.0);
  EXPECT_EQ(rec.source().frames_lost(), 4u);
  cam.cue({.at_sequence = 10, .fault = Fault::drop, .count = 5});  // in the reopened stream
  rec.run_for(1.0);
  EXPECT_EQ(rec.source().reopens(), 1u);
  EXPECT_EQ(rec.source().frames_lost(), 9u);
}

TEST(UvcFaults, UnplugForGoodKeepsRetryingAtTheCap) {
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({.at_sequence = 2, .fault = Fault::unplug});  // never comes back
  Recovering rec(cam);
  const Outcome r = rec.run_for(60.0);
  // 0.5, 1, 2, 4, 8, then every 10 s: 1 + about 9 failed opens in a minute, no frame, no hang.
  EXPECT_EQ(r.frames, 2);
  EXPECT_GE(r.errors.size(), 9u);
  EXPECT_LE(r.errors.size(), 11u);
  EXPECT_TRUE(contains(io::to_string(rec.source().status()), "No such file or directory"));
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

}  // namespace
}  // namespace cdpr::test
