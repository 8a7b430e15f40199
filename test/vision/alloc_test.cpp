// No heap allocation per frame once warmed up: global operator new is replaced in this test
// binary and counts while a test holds the gate open.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "cdpr/vision/detector.hpp"
#include "alloc_counter.hpp"
#include "synth.hpp"


namespace cdpr::vision {
namespace {

using Gate = ::cdpr::test::AllocationGate;

cv::Mat scene(Point2 eff_px) {
  cv::Mat img = test::background(1920, 1080);
  test::paint_quad(img, test::square({260, 170}, 84), {42, 38, 196});
  test::paint_quad(img, test::square({1247, 170}, 84), {42, 38, 196});
  test::paint_quad(img, test::square(eff_px, 116.5), {42, 38, 196});
  return test::finish(img, 0.8, 1.0, 3);
}

TEST(Allocation, NoHeapAllocationPerFrameOnceWarm) {
  auto det = LandmarkDetector::create(VisionConfig{});
  ASSERT_TRUE(det);
  const cv::Mat a = scene({700, 600}), b = scene({706, 596});
  const test::Planes pa = test::to_ycbcr420(a), pb = test::to_ycbcr420(b);
  const cv::Mat none = test::finish(test::background(1920, 1080), 0, 1.0, 4);
  // Warm up: full frame and tracking on both paths, and a failing frame.
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(det->detect(pa.view()).ok);
    ASSERT_TRUE(det->detect(pb.view()).ok);
    ASSERT_TRUE(det->detect_bgr(test::bgr_view(a)).ok);
    det->detect_bgr(test::bgr_view(none));
    det->reset_tracking();
  }
  long n = 0;
  {
    Gate g;
    for (int i = 0; i < 3; ++i) {
      const auto& r1 = det->detect(pa.view());  // full frame after the reset, then tracked
      const auto& r2 = det->detect(pb.view());
      if (!r1.ok || !r2.ok) break;
      det->detect_bgr(test::bgr_view(b));
      det->detect_bgr(test::bgr_view(none));  // lost: error message and full-frame search
      det->reset_tracking();
    }
    n = g.count();
  }
  EXPECT_EQ(n, 0) << "heap allocations in 12 warm frames";
  EXPECT_TRUE(det->detect(pa.view()).ok);
}

}  // namespace
}  // namespace cdpr::vision
