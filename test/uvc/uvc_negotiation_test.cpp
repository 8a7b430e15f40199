// Format, size, rate and buffer negotiation of the real V4l2Camera against the emulated C920:
// the driver adjusts what it is asked to the nearest mode it has, and the camera code must
// report what it got, not what it asked for.
#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::FakeUvc;

TEST(UvcNegotiation, PicksMjpeg1080p30WhenAsked) {
  FakeUvc cam(camera_serving(1920, 1080));
  auto c = open_camera(options(1920, 1080, 30));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->pixel_format(), "MJPG");
  EXPECT_EQ(c->width_px(), 1920);
  EXPECT_EQ(c->height_px(), 1080);
  EXPECT_DOUBLE_EQ(c->fps(), 30.0);
  EXPECT_EQ(c->describe(), "v4l2 /dev/video-fake0 1920x1080 MJPG 30 fps");
  const fake_uvc::Mode m = cam.current_mode();
  EXPECT_EQ(m.fourcc, V4L2_PIX_FMT_MJPEG);
  EXPECT_EQ(m.intervals.at(0).denominator, 30u);
  EXPECT_TRUE(cam.stats().streaming);
  io::FrameBuffer buf(1920, 1080);
  ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
  EXPECT_EQ(buf.width_px(), 1920);
  EXPECT_EQ(buf.height_px(), 1080);
}

TEST(UvcNegotiation, ReportsTheSmallerModeOfALesserCamera) {
  fake_uvc::Config cfg = camera_serving(1280, 720);
  // A cheaper camera: MJPG up to 720p only, at most 15 fps there.
  cfg.modes = {{V4L2_PIX_FMT_MJPEG, 1280, 720, {{1, 15}, {1, 10}}}, {V4L2_PIX_FMT_MJPEG, 640, 480, {{1, 30}}}};
  FakeUvc cam(cfg);
  auto c = open_camera(options(1920, 1080, 30));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->width_px(), 1280);
  EXPECT_EQ(c->height_px(), 720);
  EXPECT_DOUBLE_EQ(c->fps(), 15.0);
  EXPECT_EQ(c->describe(), "v4l2 /dev/video-fake0 1280x720 MJPG 15 fps (asked 1920x1080 30 fps)");
  io::FrameBuffer buf(1920, 1080);
  ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
  EXPECT_EQ(buf.width_px(), 1280);
}

TEST(UvcNegotiation, Yuyv1080pComesAtFiveFps) {
  FakeUvc cam(camera_serving(1920, 1080));
  auto c = open_camera(options(1920, 1080, 30, {"yuyv"}));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->pixel_format(), "YUYV");
  EXPECT_EQ(c->width_px(), 1920);
  EXPECT_DOUBLE_EQ(c->fps(), 5.0);
  EXPECT_EQ(c->bytes_per_line(), 1920u * 2);
  EXPECT_NE(c->describe().find("(asked 1920x1080 30 fps)"), std::string::npos);
}

TEST(UvcNegotiation, FallsBackToTheNextFormatTheCameraHas) {
  fake_uvc::Config cfg;  // a YUYV-only camera: S_FMT MJPG gives YUYV back
  cfg.modes = {{V4L2_PIX_FMT_YUYV, 640, 480, {{1, 30}}}};
  FakeUvc cam(cfg);
  auto c = open_camera(options(640, 480, 30));
  ASSERT_TRUE(c);
  EXPECT_EQ(c->pixel_format(), "YUYV");
  c.reset();
  auto refused = io::V4l2Camera::open(options(640, 480, 30, {"mjpeg"}));
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message, "/dev/video-fake0: none of the pixel formats mjpeg is supported");
}

TEST(UvcNegotiation, ACameraInUseSaysSo) {
  FakeUvc cam(camera_serving(640, 480));
  auto first = open_camera(options(640, 480, 30));  // another program streaming from it
  ASSERT_TRUE(first);
  auto second = io::V4l2Camera::open(options(640, 480, 30));
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().message,
            "/dev/video-fake0: VIDIOC_S_FMT: Device or resource busy (is another program using the camera?)");
  EXPECT_EQ(cam.stats().open_fds, 1);
}

TEST(UvcNegotiation, UsesTheBufferCountTheDriverGives) {
  fake_uvc::Config more = camera_serving(640, 480);
  more.min_buffers = 6;  // asked 4, given 6
  {
    FakeUvc cam(more);
    auto c = open_camera(options(640, 480, 30));
    ASSERT_TRUE(c);
    EXPECT_EQ(cam.stats().buffers, 6u);
    EXPECT_EQ(cam.stats().live_mappings, 6);
    io::FrameBuffer buf(640, 480);
    for (int i = 0; i < 20; ++i) ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
  }
  fake_uvc::Config fewer = camera_serving(640, 480);
  fewer.min_buffers = 1;
  fewer.max_buffers = 2;  // asked 4, given 2: still enough to stream
  FakeUvc cam(fewer);
  auto c = open_camera(options(640, 480, 30));
  ASSERT_TRUE(c);
  EXPECT_EQ(cam.stats().buffers, 2u);
  io::FrameBuffer buf(640, 480);
  for (int i = 0; i < 20; ++i) ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
}

TEST(UvcNegotiation, OneBufferIsRefusedAndNothingLeaks) {
  fake_uvc::Config one = camera_serving(640, 480);
  one.min_buffers = 1;
  one.max_buffers = 1;
  FakeUvc cam(one);
  auto c = io::V4l2Camera::open(options(640, 480, 30));
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().message, "/dev/video-fake0: driver gave only 1 buffers");
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

// The emulation itself, through the raw API: what the camera code relies on.
TEST(UvcEmulation, EnumeratesTheC920Modes) {
  FakeUvc cam(fake_uvc::Config{});
  const int fd = ::open("/dev/video-fake0", O_RDWR);
  ASSERT_GE(fd, 0);
  std::vector<std::uint32_t> formats;
  for (v4l2_fmtdesc d{.index = 0, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE}; ::ioctl(fd, VIDIOC_ENUM_FMT, &d) == 0; ++d.index) {
    formats.push_back(d.pixelformat);
  }
  EXPECT_EQ(formats, (std::vector<std::uint32_t>{V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}));
  v4l2_frmivalenum iv{};
  iv.pixel_format = V4L2_PIX_FMT_YUYV;
  iv.width = 1920;
  iv.height = 1080;
  ASSERT_EQ(::ioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &iv), 0);
  EXPECT_EQ(iv.discrete.numerator, 1u);
  EXPECT_EQ(iv.discrete.denominator, 5u);
  iv.index = 1;
  EXPECT_EQ(::ioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &iv), -1);  // 1080p YUYV: 5 fps only
  EXPECT_EQ(errno, EINVAL);
  v4l2_frmsizeenum fs{};
  fs.pixel_format = V4L2_PIX_FMT_MJPEG;
  ASSERT_EQ(::ioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs), 0);
  EXPECT_EQ(fs.discrete.width, 1920u);
  char byte;
  EXPECT_EQ(::read(fd, &byte, 1), -1);  // no read() I/O on uvcvideo
  EXPECT_EQ(::ioctl(fd, VIDIOC_G_INPUT, &byte), -1);
  EXPECT_EQ(errno, ENOTTY);
  EXPECT_EQ(::close(fd), 0);
  EXPECT_EQ(cam.stats().open_fds, 0);
}

}  // namespace
}  // namespace cdpr::test
