// Camera controls from capture.controls, set by the real V4l2Camera on the emulated C920 and
// read back, with the quirks real cameras have: a manual value refused or ignored while its
// auto mode is on, values rounded to the control's step, a control the camera lacks.
#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "config/config_errors.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::FakeUvc;

io::V4l2Options with_controls(std::vector<io::V4l2Control> controls) {
  io::V4l2Options o = options(320, 240, 30);
  o.controls = std::move(controls);
  return o;
}

TEST(UvcControls, ControlsFromTheConfigAreSetAndReadBack) {
  // Listed manual-first on purpose: the camera code must turn the auto modes off first.
  const Config cfg = parse_config(kMinimalConfig + R"(capture:
  source: v4l2
  device: /dev/video-fake0
  width_px: 320
  height_px: 240
  controls: {focus_absolute: 30, exposure_time_absolute: 200, focus_automatic_continuous: 0,
             auto_exposure: 1, white_balance_automatic: 0}
)",
                                  "t.yaml");
  ASSERT_EQ(cfg.capture.controls.size(), 5u);
  FakeUvc cam(camera_serving(320, 240));
  auto c = open_camera(io::v4l2_options(cfg.capture));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->control_problems(), "");
  ASSERT_EQ(c->controls().size(), 5u);
  for (const io::V4l2ControlResult& r : c->controls()) EXPECT_EQ(r.held, r.wanted) << r.name;
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_AUTO), 0);
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_ABSOLUTE), 30);
  EXPECT_EQ(cam.control(V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(cam.control(V4L2_CID_EXPOSURE_ABSOLUTE), 200);
  EXPECT_EQ(cam.control(V4L2_CID_AUTO_WHITE_BALANCE), 0);
}

TEST(UvcControls, AManualValueWhileItsAutoModeIsOnIsReportedNotApplied) {
  FakeUvc cam(camera_serving(320, 240));  // EBUSY, as a C920 stalls the request
  auto c = open_camera(with_controls({{"focus_absolute", 30}}));
  ASSERT_TRUE(c);  // still a camera: frames come, the report says what it holds
  EXPECT_EQ(c->control_problems(), "focus_absolute=30: refused: Device or resource busy");
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_ABSOLUTE), 0);
  io::FrameBuffer buf(320, 240);
  EXPECT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
}

TEST(UvcControls, AnIgnoredValueIsSeenOnReadBack) {
  fake_uvc::Config cfg = camera_serving(320, 240);
  cfg.inactive_set_errno = 0;  // accepted and ignored, as the V4L2 spec allows
  FakeUvc cam(cfg);
  auto c = open_camera(with_controls({{"exposure_time_absolute", 100}, {"focus_absolute", 33}, {"focus_automatic_continuous", 0}}));
  ASSERT_TRUE(c);
  // Exposure stays automatic (aperture priority), so 100 is ignored; focus is rounded to its step of 5.
  EXPECT_EQ(c->control_problems(), "exposure_time_absolute=100: camera holds 250; focus_absolute=33: camera holds 35");
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_ABSOLUTE), 35);
}

TEST(UvcControls, AMissingControlIsReportedAndAnUnknownNameRefused) {
  fake_uvc::Config cfg = camera_serving(320, 240);
  cfg.missing_controls = {V4L2_CID_FOCUS_AUTO, V4L2_CID_FOCUS_ABSOLUTE};  // a fixed-focus camera
  FakeUvc cam(cfg);
  auto c = open_camera(with_controls({{"focus_automatic_continuous", 0}, {"gain", 40}}));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->control_problems(), "focus_automatic_continuous=0: not supported by this camera");
  EXPECT_EQ(cam.control(V4L2_CID_GAIN), 40);
  c.reset();
  auto bad = io::V4l2Camera::open(with_controls({{"focus_auto", 0}}));
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "/dev/video-fake0: unknown camera control 'focus_auto'");
  EXPECT_EQ(cam.stats().open_fds, 0);
}

TEST(UvcControls, ConfigNamesAreTheCameraCodesAndUnknownOnesAreConfigErrors) {
  for (const std::string& name : camera_control_names()) EXPECT_NE(io::v4l2_control_id(name), 0u) << name;
  EXPECT_EQ(config_error(kMinimalConfig + "capture: {controls: {focus_auto: 0}}\n", "t.yaml"),
            "t.yaml:3: capture.controls.focus_auto: unknown key");
  EXPECT_TRUE(parse_config(kMinimalConfig, "t.yaml").capture.controls.empty());
}

// The raw control API as the emulation answers it.
TEST(UvcEmulation, ControlsAsUvcvideoAnswers) {
  fake_uvc::Config cfg;
  cfg.missing_controls = {V4L2_CID_GAIN};
  FakeUvc cam(cfg);
  const int fd = ::open("/dev/video-fake0", O_RDWR);
  ASSERT_GE(fd, 0);
  v4l2_queryctrl q{.id = V4L2_CID_FOCUS_ABSOLUTE};
  ASSERT_EQ(::ioctl(fd, VIDIOC_QUERYCTRL, &q), 0);
  EXPECT_TRUE(q.flags & V4L2_CTRL_FLAG_INACTIVE);  // auto focus is on
  EXPECT_EQ(q.step, 5);
  int listed = 0;
  for (v4l2_queryctrl n{.id = V4L2_CTRL_FLAG_NEXT_CTRL}; ::ioctl(fd, VIDIOC_QUERYCTRL, &n) == 0; n.id |= V4L2_CTRL_FLAG_NEXT_CTRL) ++listed;
  EXPECT_EQ(listed, 9);
  v4l2_querymenu m{.id = V4L2_CID_EXPOSURE_AUTO, .index = V4L2_EXPOSURE_AUTO};
  EXPECT_EQ(::ioctl(fd, VIDIOC_QUERYMENU, &m), -1);  // a C920 has manual and aperture priority only
  v4l2_ext_control ec[2]{};
  ec[0].id = V4L2_CID_FOCUS_AUTO;
  ec[0].value = 0;
  ec[1].id = V4L2_CID_GAIN;
  ec[1].value = 5;
  v4l2_ext_controls ecs{};
  ecs.which = V4L2_CTRL_WHICH_CUR_VAL;
  ecs.count = 2;
  ecs.controls = ec;
  EXPECT_EQ(::ioctl(fd, VIDIOC_S_EXT_CTRLS, &ecs), -1);
  EXPECT_EQ(errno, EINVAL);
  EXPECT_EQ(ecs.error_idx, 2u);  // nothing applied
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_AUTO), 1);
  ecs.count = 1;
  ASSERT_EQ(::ioctl(fd, VIDIOC_S_EXT_CTRLS, &ecs), 0);
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_AUTO), 0);
  ec[0].id = V4L2_CID_FOCUS_ABSOLUTE;
  ec[0].value = 100;
  ASSERT_EQ(::ioctl(fd, VIDIOC_S_EXT_CTRLS, &ecs), 0);
  ASSERT_EQ(::ioctl(fd, VIDIOC_G_EXT_CTRLS, &ecs), 0);
  EXPECT_EQ(ec[0].value, 100);
  ::close(fd);
}

}  // namespace
}  // namespace cdpr::test
