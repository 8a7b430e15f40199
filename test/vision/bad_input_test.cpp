// Bad input gets a clear one-line error, never a crash: truncated or corrupt JPEG, zero-size
// frames, wrong channel count, inconsistent planes, a frame with no red at all.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "cdpr/vision/detector.hpp"
#include "cdpr/io/jpeg_planes.hpp"
#include "synth.hpp"

namespace cdpr::vision {
namespace {

std::vector<std::uint8_t> jpeg_of_scene() {
  cv::Mat img = test::background(640, 480);
  test::paint_quad(img, test::square({100, 100}, 60), {42, 38, 196});
  const cv::Mat bgr = test::finish(img, 0.7, 1.0, 5);
  std::vector<std::uint8_t> bytes;
  cv::imencode(".jpg", bgr, bytes, {cv::IMWRITE_JPEG_QUALITY, 85});
  return bytes;
}

bool one_line(const std::string& s) { return !s.empty() && s.find('\n') == std::string::npos; }

TEST(BadInput, TruncatedJpegIsAnError) {
  auto bytes = jpeg_of_scene();
  ASSERT_TRUE(io::decode_jpeg_planes(bytes));
  bytes.resize(bytes.size() / 2);
  auto r = io::decode_jpeg_planes(bytes);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("truncated"), std::string::npos) << r.error().message;
  EXPECT_TRUE(one_line(r.error().message));
}

TEST(BadInput, CorruptJpegIsAnError) {
  auto bytes = jpeg_of_scene();
  // Garbage over the frame header and the entropy-coded data.
  for (std::size_t i = 20; i < bytes.size() - 2; i += 7) bytes[i] = static_cast<std::uint8_t>(bytes[i] ^ 0x5A);
  auto r = io::decode_jpeg_planes(bytes);
  ASSERT_FALSE(r);
  EXPECT_TRUE(one_line(r.error().message));
  const std::vector<std::uint8_t> not_jpeg{'G', 'I', 'F', '8', '9', 'a'};
  auto n = io::decode_jpeg_planes(not_jpeg);
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("not a JPEG"), std::string::npos);
  EXPECT_FALSE(io::decode_jpeg_planes({}));
  EXPECT_FALSE(io::read_jpeg_planes("/nonexistent/frame.jpg"));
}

TEST(BadInput, ZeroSizeAndWrongChannels) {
  auto det = LandmarkDetector::create(VisionConfig{});
  ASSERT_TRUE(det);
  const DetectionResult& a = det->detect(YCbCrView{});
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.error.find("empty"), std::string::npos);
  std::vector<std::uint8_t> px(100 * 100 * 3, 0);
  const DetectionResult& b = det->detect_bgr(BgrView{px.data(), 0, 100, 300, 3});
  EXPECT_FALSE(b.ok);
  const DetectionResult& c = det->detect_bgr(BgrView{px.data(), 100, 100, 100, 1});
  EXPECT_FALSE(c.ok);
  EXPECT_NE(c.error.find("3-channel"), std::string::npos) << c.error;
  const DetectionResult& d = det->detect_bgr(BgrView{px.data(), 100, 100, 100, 3});  // stride too small
  EXPECT_FALSE(d.ok);
  // Chroma planes that match no subsampling of the luma plane.
  std::vector<std::uint8_t> y(64 * 64, 0), cbcr(10 * 10, 128);
  YCbCrView v{{y.data(), 64, 64, 64}, {cbcr.data(), 10, 10, 10}, {cbcr.data(), 10, 10, 10}};
  const DetectionResult& e = det->detect(v);
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.error.find("inconsistent"), std::string::npos);
  EXPECT_TRUE(one_line(e.error));
}

TEST(BadInput, FrameWithoutRed) {
  auto det = LandmarkDetector::create(VisionConfig{});
  ASSERT_TRUE(det);
  const cv::Mat green = test::finish(test::background(1920, 1080), 0, 2.0, 9);
  const DetectionResult& r = det->detect_bgr(test::bgr_view(green));
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "no red landmark found");
  EXPECT_FALSE(r.has_effector);
  const test::Planes p = test::to_ycbcr420(green);
  const DetectionResult& q = det->detect(p.view());
  EXPECT_FALSE(q.ok);
  EXPECT_EQ(q.error, "no red landmark found");
}

TEST(BadInput, InconsistentConfigIsRefused) {
  VisionConfig c;
  c.measurement = "pose";
  auto a = LandmarkDetector::create(c);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("intrinsics"), std::string::npos);
  c.measurement = "homography";
  auto b = LandmarkDetector::create(c);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("four"), std::string::npos);
  c.measurement = "auto";
  auto d = LandmarkDetector::create(c);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->mode(), "similarity");
}

}  // namespace
}  // namespace cdpr::vision
