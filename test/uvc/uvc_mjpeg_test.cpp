// MJPEG as UVC cameras send it: without Huffman tables (DHT), sometimes cut short, sometimes
// with junk after the end-of-image marker, sometimes flagged corrupt by the driver. A bad frame
// is an error for that frame only: the camera is not reopened for it.
#include <gtest/gtest.h>

#include <cmath>

#include "cdpr/io/mjpeg_decoder.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::FakeUvc;

// A frame's planes are the same with and without its DHT, decoded directly and through the camera.
void check_dht_less(const std::vector<std::uint8_t>& jpeg) {
  ASSERT_TRUE(fake_uvc::has_dht(jpeg));
  const auto bare = fake_uvc::strip_dht(jpeg);
  ASSERT_FALSE(fake_uvc::has_dht(bare));
  ASSERT_LT(bare.size(), jpeg.size());
  io::MjpegDecoder dec;
  io::FrameBuffer with(640, 480), without(640, 480);
  ASSERT_TRUE(dec.decode(jpeg, with));
  ASSERT_TRUE(dec.decode(bare, without)) << "libjpeg-turbo falls back to the standard tables";
  EXPECT_EQ(planes(without), planes(with));
  // And through the camera, which strips DHT from every frame as a C920 does.
  fake_uvc::Config cfg;
  cfg.frames = fake_uvc::jpeg_frames({jpeg});
  FakeUvc cam(cfg);
  auto c = open_camera(options(640, 480, 30));
  ASSERT_TRUE(c);
  io::FrameBuffer got(640, 480);
  ASSERT_EQ(c->grab(got, 1.0).value(), io::GrabStatus::frame);
  EXPECT_EQ(planes(got), planes(with));
}

TEST(UvcMjpeg, DhtLessFramesDecodeToTheSamePlanesAsWithTables) {
  // 4:2:2 is what a C920's MJPEG is; 4:2:0 what many other webcams send.
  for (const int subsampling : {TJSAMP_422, TJSAMP_420}) {
    SCOPED_TRACE(subsampling);
    check_dht_less(encode_jpeg(synthetic_scene(640, 480, 1), subsampling, 85));
  }
}

TEST(UvcMjpeg, DamagedFramesAreErrorsForThemselvesOnly) {
  const auto images = scenes(640, 480, 2);
  fake_uvc::Config cfg;
  cfg.frames = fake_uvc::jpeg_frames(images);
  FakeUvc cam(cfg);
  cam.cue({.at_sequence = 2, .fault = fake_uvc::Fault::cut_short, .count = 4000});
  cam.cue({.at_sequence = 4, .fault = fake_uvc::Fault::garbage_after_eoi, .count = 700});
  cam.cue({.at_sequence = 5, .fault = fake_uvc::Fault::flag_error});
  auto c = open_camera(options(640, 480, 30));
  ASSERT_TRUE(c);
  io::FrameBuffer buf(640, 480);
  std::vector<std::vector<std::uint8_t>> good;  // by sequence
  std::vector<std::string> errors;
  for (int i = 0; i < 7; ++i) {
    auto r = c->grab(buf, 1.0);
    if (r) {
      ASSERT_EQ(*r, io::GrabStatus::frame);
      good.resize(buf.sequence + 1);
      good[buf.sequence] = planes(buf);
      continue;
    }
    EXPECT_TRUE(c->last_error_was_frame()) << r.error().message;
    errors.push_back(std::to_string(buf.sequence) + ": " + r.error().message);
  }
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0].substr(0, 3), "2: ");  // cut short: libjpeg's warning is an error here
  EXPECT_EQ(errors[1], "5: /dev/video-fake0: driver flagged a corrupt frame");
  ASSERT_EQ(good.size(), 7u);
  // Junk after EOI is ignored: frame 4 shows image 0 exactly like frame 0 (and 6).
  EXPECT_EQ(good[4], good[0]);
  EXPECT_EQ(good[6], good[0]);
  EXPECT_NE(good[3], good[0]);
  EXPECT_EQ(cam.stats().opens, 1u);
}

TEST(UvcMjpeg, ReopeningSourceKeepsTheCameraThroughBadFrames) {
  FakeUvc cam(camera_serving(320, 240));
  for (std::uint64_t s = 3; s < 30; s += 5) cam.cue({.at_sequence = s, .fault = fake_uvc::Fault::cut_short, .count = 900});
  io::ReopeningSource src(
      [&]() -> Result<std::unique_ptr<io::FrameSource>> {
        auto c = io::V4l2Camera::open(options(320, 240, 30));
        if (!c) return fail(c.error().message);
        return std::unique_ptr<io::FrameSource>(std::move(*c));
      },
      io::Backoff(0.5, 2, 10), 2.0,
      {[&] { return static_cast<double>(cam.now_ns()) * 1e-9; }, [&](double s) { cam.advance_ns(static_cast<std::int64_t>(std::ceil(s * 1e9))); }});
  io::FrameBuffer buf(320, 240);
  int frames = 0, errors = 0;
  for (int i = 0; i < 40; ++i) {
    auto r = src.grab(buf, 0.1);
    if (!r) {
      ++errors;
      EXPECT_TRUE(src.last_error_was_frame());
      EXPECT_EQ(io::to_string(src.status()), "ok");
    } else if (*r == io::GrabStatus::frame) {
      ++frames;
    }
  }
  EXPECT_EQ(errors, 6);
  EXPECT_EQ(frames, 34);
  EXPECT_EQ(src.reopens(), 0u);
  EXPECT_EQ(cam.stats().opens, 1u);
}

}  // namespace
}  // namespace cdpr::test
