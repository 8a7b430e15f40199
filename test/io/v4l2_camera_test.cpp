// No camera on the build machine: what can be tested without one is the failure handling
// (missing device, a non-V4L2 device, a regular file) and the reopen policy with a fake clock.
#include "cdpr/io/v4l2_camera.hpp"

#include <gtest/gtest.h>

#include <deque>

namespace cdpr::io {
namespace {

TEST(V4l2Camera, MissingDeviceIsAClearError) {
  auto cam = V4l2Camera::open({.device = "/dev/video-cdpr-missing"});
  ASSERT_FALSE(cam);
  EXPECT_EQ(cam.error().message, "/dev/video-cdpr-missing: No such file or directory");
}

TEST(V4l2Camera, NonV4l2DeviceFailsCleanly) {
  auto cam = V4l2Camera::open({.device = "/dev/null"});
  ASSERT_FALSE(cam);
  EXPECT_NE(cam.error().message.find("/dev/null: not a V4L2 device"), std::string::npos) << cam.error().message;
  auto file = V4l2Camera::open({.device = CDPR_SOURCE_DIR "/config/default.yaml"});
  ASSERT_FALSE(file);
  EXPECT_NE(file.error().message.find("not a device"), std::string::npos);
}

TEST(Backoff, GrowsToTheCapAndResets) {
  Backoff b(0.5, 2.0, 5.0);
  EXPECT_DOUBLE_EQ(b.on_failure(), 0.5);
  EXPECT_DOUBLE_EQ(b.on_failure(), 1.0);
  EXPECT_DOUBLE_EQ(b.on_failure(), 2.0);
  EXPECT_DOUBLE_EQ(b.on_failure(), 4.0);
  EXPECT_DOUBLE_EQ(b.on_failure(), 5.0);
  EXPECT_DOUBLE_EQ(b.on_failure(), 5.0);
  EXPECT_EQ(b.consecutive_failures(), 6);
  b.reset();
  EXPECT_DOUBLE_EQ(b.on_failure(), 0.5);
  Backoff flat(1.0, 1.0, 1.0);
  EXPECT_DOUBLE_EQ(flat.on_failure(), 1.0);
  EXPECT_DOUBLE_EQ(flat.on_failure(), 1.0);
}

// A scripted camera: each grab pops the next outcome.
class ScriptedSource final : public FrameSource {
 public:
  explicit ScriptedSource(std::deque<Result<GrabStatus>> script) : script_(std::move(script)) {}
  Result<GrabStatus> grab(FrameBuffer&, double) override {
    if (script_.empty()) return GrabStatus::timeout;
    auto r = script_.front();
    script_.pop_front();
    return r;
  }
  std::string describe() const override { return "scripted"; }

 private:
  std::deque<Result<GrabStatus>> script_;
};

TEST(ReopeningSource, ReopensWithBackoffAfterFailures) {
  double now = 100.0;
  std::vector<double> slept, attempts;
  int opens = 0;
  ReopeningSource src(
      [&]() -> Result<std::unique_ptr<FrameSource>> {
        attempts.push_back(now);
        ++opens;
        if (opens <= 2) return fail("/dev/video0: No such file or directory");
        if (opens == 3) {
          return std::unique_ptr<FrameSource>(new ScriptedSource(
              {GrabStatus::frame, GrabStatus::frame, fail("/dev/video0: VIDIOC_DQBUF: No such device")}));
        }
        return std::unique_ptr<FrameSource>(new ScriptedSource({GrabStatus::frame}));
      },
      Backoff(0.5, 2.0, 10.0), 2.0,
      ReopeningSource::Clock{[&] { return now; },
                             [&](double s) {
                               slept.push_back(s);
                               now += s;
                             }});
  FrameBuffer buf(8, 8);
  EXPECT_EQ(to_string(src.status()), "opening");
  auto r = src.grab(buf, 1.0);  // attempt 1 fails at t=100: next at 100.5
  ASSERT_FALSE(r);
  EXPECT_EQ(to_string(src.status()), "reopening in 0.5 s: /dev/video0: No such file or directory");
  EXPECT_EQ(src.grab(buf, 0.2).value(), GrabStatus::timeout);  // waits 0.2 of the 0.5
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::timeout);  // waits the remaining 0.3
  EXPECT_FALSE(src.grab(buf, 1.0));                            // attempt 2 at 100.5 fails: wait 1.0
  EXPECT_EQ(src.grab(buf, 5.0).value(), GrabStatus::timeout);
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::frame);    // attempt 3 at 101.5 opens
  EXPECT_TRUE(src.is_open());
  EXPECT_EQ(to_string(src.status()), "ok");
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::frame);
  auto gone = src.grab(buf, 1.0);  // the camera disappears: reported once, then reopened
  ASSERT_FALSE(gone);
  EXPECT_NE(gone.error().message.find("No such device"), std::string::npos);
  EXPECT_FALSE(src.is_open());
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::timeout);  // backoff was reset by the frames: 0.5 s
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::frame);
  ASSERT_EQ(attempts.size(), 4u);
  EXPECT_DOUBLE_EQ(attempts[0], 100.0);
  EXPECT_DOUBLE_EQ(attempts[1], 100.5);
  EXPECT_DOUBLE_EQ(attempts[2], 101.5);
  EXPECT_DOUBLE_EQ(attempts[3], 102.0);
  EXPECT_EQ(src.reopens(), 1u);
  ASSERT_EQ(slept.size(), 4u);
  EXPECT_DOUBLE_EQ(slept[0], 0.2);
  EXPECT_NEAR(slept[1], 0.3, 1e-12);
}

TEST(ReopeningSource, SilentCameraCountsAsFailed) {
  double now = 0;
  int opens = 0;
  ReopeningSource src(
      [&]() -> Result<std::unique_ptr<FrameSource>> {
        ++opens;
        return std::unique_ptr<FrameSource>(new ScriptedSource({GrabStatus::frame}));
      },
      Backoff(1.0, 2.0, 10.0), 2.0, ReopeningSource::Clock{[&] { return now; }, [&](double s) { now += s; }});
  FrameBuffer buf(8, 8);
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::frame);
  now += 1.5;
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::timeout);  // silent 1.5 s: still fine
  now += 1.0;
  auto r = src.grab(buf, 1.0);  // silent 2.5 s > 2 s
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "scripted: no frame for 2.5 s");
  EXPECT_EQ(opens, 1);
  EXPECT_EQ(src.grab(buf, 2.0).value(), GrabStatus::timeout);
  EXPECT_EQ(src.grab(buf, 1.0).value(), GrabStatus::frame);
  EXPECT_EQ(opens, 2);
}

}  // namespace
}  // namespace cdpr::io
