// Odd frame sizes: libjpeg-turbo writes whole sampling units (a 613x459 4:2:0 JPEG fills
// 614x460 luma bytes), which overran the planes of both JPEG decoders. Every subsampling at
// odd and tiny sizes decodes into exactly-sized buffers (ASan watches the bounds) with the
// visible size and the same pixels from both decoders; and a landmark frame cropped to an odd
// size (top-left kept) measures the same positions as the whole frame within 0.01 px on every
// path: BGR, JPEG through the daemon's decoder, JPEG through the vision decoder.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/vision/detector.hpp"
#include "cdpr/io/jpeg_planes.hpp"
#include "io/frame_test_support.hpp"

namespace cdpr::io {
namespace {

const std::string kClean = std::string(CDPR_SOURCE_DIR) + "/data/frames/clean_00.jpg";

struct Sub {
  int tj, cw_div, ch_div;
  const char* name;
};
constexpr Sub kSubs[] = {{TJSAMP_420, 2, 2, "4:2:0"}, {TJSAMP_422, 2, 1, "4:2:2"}, {TJSAMP_440, 1, 2, "4:4:0"},
                         {TJSAMP_444, 1, 1, "4:4:4"}};

TEST(OddSize, EverySubsamplingFitsItsPlanesInBothDecoders) {
  MjpegDecoder dec;
  const std::pair<int, int> sizes[] = {{1, 1}, {3, 5}, {17, 9}, {613, 459}, {614, 459}, {613, 460}};
  for (const auto& [w, h] : sizes) {
    const test::Bgr img = test::synthetic_scene(std::max(w, 6), std::max(h, 6), 1);
    test::Bgr cut{w, h, {}};
    for (int y = 0; y < h; ++y) {
      cut.px.insert(cut.px.end(), img.px.begin() + y * img.width * 3, img.px.begin() + (y * img.width + w) * 3);
    }
    for (const Sub& s : kSubs) {
      SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h) + " " + s.name);
      const auto jpeg = test::encode_jpeg(cut, s.tj);
      ASSERT_FALSE(jpeg.empty());
      FrameBuffer frame(w, h);  // exactly the image: the worst case for the padding
      auto r = dec.decode(jpeg, frame);
      ASSERT_TRUE(r) << r.error().message;
      auto p = decode_jpeg_planes(jpeg);
      ASSERT_TRUE(p) << p.error().message;
      const YCbCrView a = frame.view(), b = p->view();
      const int cw = (w + s.cw_div - 1) / s.cw_div, ch = (h + s.ch_div - 1) / s.ch_div;
      EXPECT_EQ(a.y.width, w);
      EXPECT_EQ(a.y.height, h);
      EXPECT_EQ(a.cr.width, cw);
      EXPECT_EQ(a.cr.height, ch);
      EXPECT_EQ(b.cr.width, cw);
      EXPECT_EQ(b.cr.height, ch);
      for (int y = 0; y < h; ++y) ASSERT_EQ(0, std::memcmp(a.y.row(y), b.y.row(y), static_cast<std::size_t>(w)));
      for (int y = 0; y < ch; ++y) ASSERT_EQ(0, std::memcmp(a.cr.row(y), b.cr.row(y), static_cast<std::size_t>(cw)));
      // Interior luma is the picture (the padding column and row are not part of it).
      const std::uint8_t* px = cut.at(w / 2, h / 2);
      EXPECT_NEAR(a.y.row(h / 2)[w / 2], 0.299 * px[2] + 0.587 * px[1] + 0.114 * px[0], 12.0);
    }
    // 4:1:1 (quarter-width chroma) is refused by both, saying so.
    const auto j411 = test::encode_jpeg(cut, TJSAMP_411);
    FrameBuffer frame(w, h);
    auto r = dec.decode(j411, frame);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("4:1:1"), std::string::npos) << r.error().message;
    auto p = decode_jpeg_planes(j411);
    ASSERT_FALSE(p);
    EXPECT_NE(p.error().message.find("4:1:1"), std::string::npos) << p.error().message;
  }
}

test::Bgr to_bgr(const cv::Mat& m) {
  test::Bgr b{m.cols, m.rows, {}};
  for (int y = 0; y < m.rows; ++y) b.px.insert(b.px.end(), m.ptr<std::uint8_t>(y), m.ptr<std::uint8_t>(y) + m.cols * 3);
  return b;
}

// Largest difference of any landmark corner or centre, px; all three landmarks required.
double max_diff(const vision::DetectionResult& a, const vision::DetectionResult& b) {
  EXPECT_TRUE(a.ok) << a.error;
  EXPECT_TRUE(b.ok) << b.error;
  EXPECT_EQ(a.landmarks.size(), 3u);
  if (a.landmarks.size() != b.landmarks.size()) return 1e9;
  double m = 0;
  for (std::size_t i = 0; i < a.landmarks.size(); ++i) {
    const auto &la = a.landmarks[i], &lb = b.landmarks[i];
    EXPECT_EQ(la.name, lb.name);
    m = std::max({m, std::abs(la.center_px.x - lb.center_px.x), std::abs(la.center_px.y - lb.center_px.y)});
    for (std::size_t k = 0; k < 4; ++k) {
      m = std::max({m, std::abs(la.corners_px[k].x - lb.corners_px[k].x), std::abs(la.corners_px[k].y - lb.corners_px[k].y)});
    }
  }
  return m;
}

vision::LandmarkDetector detector() {
  VisionConfig cfg;  // the layout of data/frames (clean.yaml)
  cfg.tracking = false;
  auto d = vision::LandmarkDetector::create(cfg);
  EXPECT_TRUE(d);
  return std::move(*d);
}

TEST(OddSize, CroppedLandmarkFrameMeasuresTheSamePositions) {
  const cv::Mat full = cv::imread(kClean, cv::IMREAD_COLOR);  // the scene's pixels, decoded once
  ASSERT_FALSE(full.empty());
  auto det_full = detector(), det_crop = detector();
  MjpegDecoder dec;
  FrameBuffer fa(1920, 1080), fb(1920, 1080);
  double worst = 0;
  const std::pair<int, int> crops[] = {{1917, 1077}, {1919, 1080}, {1920, 1079}};
  for (const auto& [w, h] : crops) {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    const cv::Mat crop = full(cv::Rect(0, 0, w, h)).clone();  // tight rows: reads past it are caught
    const vision::BgrView vf{full.data, full.cols, full.rows, static_cast<std::ptrdiff_t>(full.step), 3};
    const vision::BgrView vc{crop.data, crop.cols, crop.rows, static_cast<std::ptrdiff_t>(crop.step), 3};
    const double bgr = max_diff(det_full.detect_bgr(vf), det_crop.detect_bgr(vc));
    EXPECT_LE(bgr, 0.01) << "BGR";
    worst = std::max(worst, bgr);
    // JPEG: the same encoder on the whole and on the cropped pixels gives identical blocks
    // wherever a block does not touch the crop's edge, so the planes agree at the landmarks.
    for (const Sub& s : kSubs) {
      SCOPED_TRACE(s.name);
      const auto ja = test::encode_jpeg(to_bgr(full), s.tj, 90), jb = test::encode_jpeg(to_bgr(crop), s.tj, 90);
      ASSERT_TRUE(dec.decode(ja, fa));
      ASSERT_TRUE(dec.decode(jb, fb));
      const double daemon = max_diff(det_full.detect(fa.view()), det_crop.detect(fb.view()));
      EXPECT_LE(daemon, 0.01) << "daemon decoder";
      auto pa = decode_jpeg_planes(ja), pb = decode_jpeg_planes(jb);
      ASSERT_TRUE(pa && pb);
      const double vis = max_diff(det_full.detect(pa->view()), det_crop.detect(pb->view()));
      EXPECT_LE(vis, 0.01) << "vision decoder";
      worst = std::max({worst, daemon, vis});
    }
  }
  RecordProperty("max_crop_difference_px", std::to_string(worst));
  std::printf("odd crop vs whole frame: largest landmark difference %.6f px\n", worst);
}

}  // namespace
}  // namespace cdpr::io
