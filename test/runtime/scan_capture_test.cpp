// scan.capture as a folder of images: one per grab in name order, then a one-line error; a
// path that is no folder is refused when opened.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/runtime/scan_worker.hpp"

namespace cdpr::runtime {
namespace {

TEST(ScanCapture, FolderGivesItsImagesInNameOrderThenSaysSo) {
  const std::string dir = testing::TempDir() + "/scan_capture_folder";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // Written out of order; the value of every pixel tells the image.
  cv::imwrite(dir + "/b.png", cv::Mat(3, 5, CV_8UC1, cv::Scalar(20)));
  cv::imwrite(dir + "/a.png", cv::Mat(3, 5, CV_8UC1, cv::Scalar(10)));
  { std::FILE* f = std::fopen((dir + "/notes.txt").c_str(), "w"); std::fputs("not an image", f); std::fclose(f); }
  auto cap = open_scan_capture(dir);
  ASSERT_TRUE(cap) << cap.error().message;
  const ScanRequest at;
  for (const int value : {10, 20}) {
    auto img = (*cap)(at);
    ASSERT_TRUE(img) << img.error().message;
    EXPECT_EQ(img->width, 5);
    EXPECT_EQ(img->height, 3);
    ASSERT_EQ(img->gray.size(), 15u);
    EXPECT_EQ(img->gray[7], value);
  }
  auto done = (*cap)(at);
  ASSERT_FALSE(done);
  EXPECT_NE(done.error().message.find("used up"), std::string::npos) << done.error().message;
  EXPECT_EQ(done.error().message.find('\n'), std::string::npos);

  EXPECT_FALSE(open_scan_capture(dir + "/a.png"));
  std::filesystem::create_directories(dir + "/empty");
  auto empty = open_scan_capture(dir + "/empty");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("no images"), std::string::npos) << empty.error().message;
}

}  // namespace
}  // namespace cdpr::runtime
