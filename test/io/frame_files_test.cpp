#include "cdpr/io/frame_files.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "cdpr/io/yuv.hpp"
#include "io/frame_test_support.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::io {
namespace {

namespace fs = std::filesystem;

class FrameFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.path();
    for (int i = 0; i < 3; ++i) {
      scenes_.push_back(test::synthetic_scene(96, 64, i));
      std::string name = "f";  // appended, not operator+: GCC 12's false -Wrestrict (PR105329)
      name.append(std::to_string(i)).append(".jpg");
      test::write_bytes(dir_ / name, test::encode_jpeg(scenes_.back(), TJSAMP_420, 98));
    }
    scenes_.push_back(test::synthetic_scene(96, 64, 3));
    test::write_bytes(dir_ / "f3.png", test::encode_png(scenes_.back()));
    test::write_bytes(dir_ / "notes.txt", {'x'});
  }
  const cdpr::test::TempDir tmp_{"cdpr-frames-"};
  fs::path dir_;
  std::vector<test::Bgr> scenes_;
};

TEST_F(FrameFilesTest, ReplaysDirectoryInOrderThenEnds) {
  auto src = FrameFiles::open(dir_.string(), {.rate_hz = 0, .loop = false});
  ASSERT_TRUE(src) << src.error().message;
  ASSERT_EQ((*src)->files().size(), 4u);  // notes.txt ignored
  FrameBuffer buf(96, 64);
  std::int64_t last_ns = 0;
  for (std::uint64_t i = 0; i < 4; ++i) {
    auto r = (*src)->grab(buf, 1.0);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(*r, GrabStatus::frame);
    EXPECT_EQ(buf.sequence, i);
    EXPECT_GE(buf.capture_ns, last_ns);
    last_ns = buf.capture_ns;
    // Each frame is the scene it was made from (the red square sits at a scene-dependent x).
    const YCbCrView v = buf.view();
    const test::Bgr& s = scenes_[i];
    double err = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 96; ++x) {
        const std::uint8_t* p = &s.px[static_cast<std::size_t>((y * 96 + x) * 3)];
        err += std::abs(v.y.row(y)[x] - (0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]));
      }
    EXPECT_LT(err / (96 * 64), 1.5) << "frame " << i;
  }
  auto end = (*src)->grab(buf, 1.0);
  ASSERT_TRUE(end);
  EXPECT_EQ(*end, GrabStatus::end);
}

TEST_F(FrameFilesTest, PngFramesGoThroughTheBgrConversion) {
  auto src = FrameFiles::open((dir_ / "f3.png").string(), {.rate_hz = 0, .loop = true});
  ASSERT_TRUE(src) << src.error().message;
  FrameBuffer a(96, 64), b(96, 64);
  ASSERT_EQ((*src)->grab(a, 1.0).value(), GrabStatus::frame);
  ASSERT_TRUE(bgr_to_ycbcr420(scenes_[3].px.data(), 96, 64, 96 * 3, b));
  const YCbCrView va = a.view(), vb = b.view();
  for (int y = 0; y < 64; ++y) ASSERT_EQ(0, std::memcmp(va.y.row(y), vb.y.row(y), 96));
  for (int y = 0; y < 32; ++y) ASSERT_EQ(0, std::memcmp(va.cr.row(y), vb.cr.row(y), 48));
}

TEST_F(FrameFilesTest, LoopsAndPacesAtTheRate) {
  auto src = FrameFiles::open(dir_.string(), {.rate_hz = 200, .loop = true});
  ASSERT_TRUE(src);
  FrameBuffer buf(96, 64);
  std::vector<std::int64_t> t;
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ((*src)->grab(buf, 1.0).value(), GrabStatus::frame);
    t.push_back(buf.capture_ns);
  }
  EXPECT_EQ(buf.sequence, 5u);  // wrapped past the 4 files
  // Frames are stamped with their slot in the schedule: exactly one period apart, or more after
  // a stall (the schedule restarts instead of bursting), never less.
  for (std::size_t i = 1; i < t.size(); ++i) EXPECT_GE(t[i] - t[i - 1], 5'000'000);
}

TEST_F(FrameFilesTest, NotYetDueIsATimeout) {
  auto src = FrameFiles::open(dir_.string(), {.rate_hz = 0.5, .loop = true});
  ASSERT_TRUE(src);
  FrameBuffer buf(96, 64);
  ASSERT_EQ((*src)->grab(buf, 1.0).value(), GrabStatus::frame);
  EXPECT_EQ((*src)->grab(buf, 0.01).value(), GrabStatus::timeout);
}

TEST_F(FrameFilesTest, CorruptFileIsAnErrorAndReplayGoesOn) {
  auto jpeg = test::encode_jpeg(scenes_[0], TJSAMP_420);
  jpeg.resize(jpeg.size() / 2);
  test::write_bytes(dir_ / "f1.jpg", jpeg);  // truncated
  auto src = FrameFiles::open(dir_.string(), {.rate_hz = 0, .loop = false});
  ASSERT_TRUE(src);
  FrameBuffer buf(96, 64);
  EXPECT_TRUE((*src)->grab(buf, 1.0));
  auto bad = (*src)->grab(buf, 1.0);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("f1.jpg"), std::string::npos) << bad.error().message;
  EXPECT_EQ((*src)->grab(buf, 1.0).value(), GrabStatus::frame);
}

TEST(FrameFiles, OpenErrors) {
  auto missing = FrameFiles::open("/nonexistent/frames", {});
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().message, "/nonexistent/frames: no such file or directory");
  const cdpr::test::TempDir tmp("cdpr-empty-");
  const std::string empty = tmp.path().string();
  auto e = FrameFiles::open(empty, {});
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("no .jpg, .jpeg or .png files"), std::string::npos);
  EXPECT_FALSE(FrameFiles::open(std::vector<std::string>{"a.bmp"}, {}));
  EXPECT_FALSE(FrameFiles::open(std::vector<std::string>{}, {}));
  EXPECT_FALSE(FrameFiles::open(std::vector<std::string>{"a.jpg"}, {.rate_hz = -1, .loop = false}));
}

}  // namespace
}  // namespace cdpr::io
