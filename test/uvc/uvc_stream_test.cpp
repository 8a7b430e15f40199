// The buffer ring, timestamps, sequence numbers and YUYV pitch of the real V4l2Camera against
// the emulated camera (virtual clock: waiting for a frame costs no real time).
#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>

#include "cdpr/io/mjpeg_decoder.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::FakeUvc;

std::vector<std::uint8_t> yuyv_frame(std::uint32_t padding_bytes, const std::vector<std::uint8_t>& jpeg, std::uint32_t* pitch) {
  fake_uvc::Config cfg;
  cfg.frames = fake_uvc::jpeg_frames({jpeg});
  cfg.yuyv_row_padding_bytes = padding_bytes;
  FakeUvc cam(cfg);
  auto c = open_camera(options(640, 480, 30, {"yuyv"}));
  if (!c) return {};
  *pitch = c->bytes_per_line();
  io::FrameBuffer buf(640, 480);
  if (!c->grab(buf, 1.0) || buf.width_px() != 640) return {};
  return planes(buf);
}

TEST(UvcStream, YuyvWithAWideStrideDecodesLikeTightRows) {
  const auto jpeg = encode_jpeg(synthetic_scene(640, 480, 3), TJSAMP_444, 98);
  std::uint32_t tight_pitch = 0, wide_pitch = 0;
  const auto tight = yuyv_frame(0, jpeg, &tight_pitch);
  const auto wide = yuyv_frame(96, jpeg, &wide_pitch);  // padding bytes hold 0xEE
  ASSERT_FALSE(tight.empty());
  EXPECT_EQ(tight_pitch, 1280u);
  EXPECT_EQ(wide_pitch, 1376u);
  EXPECT_EQ(wide, tight);  // the padding is skipped, never read as pixels
  // And the planes are the scene's: luma within the rounding of two range conversions.
  io::MjpegDecoder dec;
  io::FrameBuffer ref(640, 480);
  ASSERT_TRUE(dec.decode(jpeg, ref));
  const PlaneView r = ref.view().y;
  int worst = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) worst = std::max(worst, std::abs(int(tight[static_cast<std::size_t>(y * 640 + x)]) - int(r.row(y)[x])));
  }
  EXPECT_LE(worst, 3);
}

TEST(UvcStream, RecyclesItsBuffersOver10000FramesWithoutLeaks) {
  FakeUvc cam(camera_serving(320, 240, 3));
  {
    auto c = open_camera(options(320, 240, 30));
    ASSERT_TRUE(c);
    ASSERT_EQ(c->width_px(), 320);
    const int buffers = static_cast<int>(cam.stats().buffers);
    io::FrameBuffer buf(320, 240);
    std::int64_t last_ns = 0;
    for (std::uint64_t i = 0; i < 10'000; ++i) {
      auto r = c->grab(buf, 1.0);
      ASSERT_TRUE(r && *r == io::GrabStatus::frame) << "frame " << i;
      ASSERT_EQ(buf.sequence, i);
      if (i > 0) {
        // 1/30 s apart on the camera's clock (µs resolution of struct timeval).
        ASSERT_NEAR(static_cast<double>(buf.capture_ns - last_ns), 1e9 / 30, 1000.0) << "frame " << i;
      }
      last_ns = buf.capture_ns;
    }
    EXPECT_EQ(c->frames_lost(), 0u);
    const fake_uvc::Stats s = cam.stats();
    EXPECT_EQ(s.dqbufs, 10'000u);
    EXPECT_EQ(s.frames_dropped, 0u);
    EXPECT_EQ(s.live_mappings, buffers);  // the same buffers all along
    EXPECT_EQ(s.open_fds, 1);
  }
  EXPECT_EQ(cam.stats().live_mappings, 0);
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_FALSE(cam.stats().streaming);
}

TEST(UvcStream, SequenceGapsAreCountedAsLostFrames) {
  FakeUvc cam(camera_serving(320, 240));
  auto c = open_camera(options(320, 240, 30));
  ASSERT_TRUE(c);
  io::FrameBuffer buf(320, 240);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
  const std::int64_t t9 = buf.capture_ns;
  // The capture thread is late by a second: the 4 queued buffers fill with frames 10..13, the
  // other 26 frames of that second find no buffer and are lost.
  cam.advance_ns(1'000'000'000);
  std::vector<std::uint64_t> seq;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
    seq.push_back(buf.sequence);
    if (i == 0) {
      EXPECT_NEAR(static_cast<double>(buf.capture_ns - t9), 1e9 / 30, 1000.0);  // its own time, not the grab's
    }
  }
  EXPECT_EQ(seq, (std::vector<std::uint64_t>{10, 11, 12, 13, 40}));
  EXPECT_EQ(c->frames_lost(), 26u);
  // Frames lost on the bus (no buffer involved) are counted the same way.
  cam.cue({.at_sequence = 45, .fault = fake_uvc::Fault::drop, .count = 3});
  for (int i = 0; i < 10; ++i) ASSERT_EQ(c->grab(buf, 1.0).value(), io::GrabStatus::frame);
  EXPECT_EQ(buf.sequence, 53u);
  EXPECT_EQ(c->frames_lost(), 29u);
  EXPECT_EQ(cam.stats().frames_dropped, 29u);
}

TEST(UvcStream, NoFrameDueIsATimeoutNotAnError) {
  FakeUvc cam(camera_serving(320, 240));
  auto c = open_camera(options(320, 240, 30));
  ASSERT_TRUE(c);
  io::FrameBuffer buf(320, 240);
  EXPECT_EQ(c->grab(buf, 0).value(), io::GrabStatus::timeout);      // nothing due yet
  EXPECT_EQ(c->grab(buf, 0.01).value(), io::GrabStatus::timeout);   // 10 ms < 33 ms
  EXPECT_EQ(c->grab(buf, 0.05).value(), io::GrabStatus::frame);
}

// The raw streaming API as the emulation answers it: what V4l2Camera relies on.
TEST(UvcEmulation, NonBlockingDqbufAndBuffersAsV4l2Says) {
  FakeUvc cam(camera_serving(640, 480));
  const int fd = ::open("/dev/video-fake0", O_RDWR | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix = {.width = 640, .height = 480, .pixelformat = V4L2_PIX_FMT_MJPEG};
  ASSERT_EQ(::ioctl(fd, VIDIOC_S_FMT, &f), 0);
  EXPECT_EQ(f.fmt.pix.sizeimage, 640u * 480 * 2);
  v4l2_requestbuffers rb{.count = 2, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  ASSERT_EQ(::ioctl(fd, VIDIOC_REQBUFS, &rb), 0);
  EXPECT_EQ(::ioctl(fd, VIDIOC_S_FMT, &f), -1);  // format fixed while buffers exist
  EXPECT_EQ(errno, EBUSY);
  v4l2_buffer b{.index = 0, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  ASSERT_EQ(::ioctl(fd, VIDIOC_QUERYBUF, &b), 0);
  void* p = ::mmap(nullptr, b.length, PROT_READ, MAP_SHARED, fd, b.m.offset);
  ASSERT_NE(p, MAP_FAILED);
  ASSERT_EQ(::ioctl(fd, VIDIOC_QBUF, &b), 0);
  EXPECT_EQ(::ioctl(fd, VIDIOC_QBUF, &b), -1);  // already queued
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(::ioctl(fd, VIDIOC_STREAMON, &type), 0);
  v4l2_buffer d{.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  EXPECT_EQ(::ioctl(fd, VIDIOC_DQBUF, &d), -1);
  EXPECT_EQ(errno, EAGAIN);
  cam.advance_ns(40'000'000);
  ASSERT_EQ(::ioctl(fd, VIDIOC_DQBUF, &d), 0);
  EXPECT_EQ(d.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC);
  EXPECT_LT(d.bytesused, d.length);
  EXPECT_EQ(d.sequence, 0u);
  const auto* jpeg = static_cast<const std::uint8_t*>(p);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);
  EXPECT_FALSE(fake_uvc::has_dht({jpeg, d.bytesused}));  // as a C920 sends MJPEG
  ASSERT_EQ(::ioctl(fd, VIDIOC_STREAMOFF, &type), 0);
  EXPECT_EQ(::munmap(p, b.length), 0);
  EXPECT_EQ(::close(fd), 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

TEST(UvcEmulation, SelectOpenatAndMmap64SeeTheDevice) {
  FakeUvc cam(camera_serving(320, 240));
  const int fd = ::openat(AT_FDCWD, "/dev/video-fake0", O_RDWR | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix = {.width = 320, .height = 240, .pixelformat = V4L2_PIX_FMT_MJPEG};
  ASSERT_EQ(::ioctl(fd, VIDIOC_S_FMT, &f), 0);
  v4l2_requestbuffers rb{.count = 2, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  ASSERT_EQ(::ioctl(fd, VIDIOC_REQBUFS, &rb), 0);
  v4l2_buffer b{.index = 0, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  ASSERT_EQ(::ioctl(fd, VIDIOC_QUERYBUF, &b), 0);
  void* p = ::mmap64(nullptr, b.length, PROT_READ, MAP_SHARED, fd, b.m.offset);
  ASSERT_NE(p, MAP_FAILED);
  ASSERT_EQ(::ioctl(fd, VIDIOC_QBUF, &b), 0);
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(::ioctl(fd, VIDIOC_STREAMON, &type), 0);
  fd_set r;
  FD_ZERO(&r);
  FD_SET(fd, &r);
  timeval none{0, 0};
  EXPECT_EQ(::select(fd + 1, &r, nullptr, nullptr, &none), 0);  // no frame due yet
  FD_SET(fd, &r);
  timeval wait{0, 100'000};
  EXPECT_EQ(::select(fd + 1, &r, nullptr, nullptr, &wait), 1);  // the first frame, 33 ms on
  EXPECT_TRUE(FD_ISSET(fd, &r));
  cam.unplug();
  FD_SET(fd, &r);
  EXPECT_EQ(::select(fd + 1, &r, nullptr, nullptr, &none), 1);  // an error reads as readable
  v4l2_buffer d{.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP};
  EXPECT_EQ(::ioctl(fd, VIDIOC_DQBUF, &d), -1);
  EXPECT_EQ(errno, ENODEV);
  EXPECT_EQ(::open("/dev/video-fake0", O_RDWR), -1);
  EXPECT_EQ(errno, ENOENT);
  EXPECT_EQ(::munmap(p, b.length), 0);  // the mapping outlives the device, as with the kernel
  EXPECT_EQ(::close(fd), 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

}  // namespace
}  // namespace cdpr::test
