// The image fuzz corpus (fuzz/corpus/image) through the daemon's frame path: FrameFiles ->
// MjpegDecoder / PNG conversion -> a pooled 1920x1080 buffer -> one tracking detector, as
// `capture.source: files` runs it. Every file is a frame or a one-line error naming it (and
// replay goes on); frame sizes change from file to file, as a camera reopened at another size
// does, and a landmark frame after any of them measures as a fresh detector measures it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cdpr/io/frame_files.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::io {
namespace {

namespace fs = std::filesystem;
const fs::path kCorpus = fs::path(CDPR_SOURCE_DIR) / "fuzz/corpus/image";

vision::LandmarkDetector detector(bool tracking) {
  VisionConfig cfg;
  cfg.tracking = tracking;
  auto d = vision::LandmarkDetector::create(cfg);
  EXPECT_TRUE(d);
  return std::move(*d);
}

std::vector<std::string> corpus() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(kCorpus)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

double max_diff(const vision::DetectionResult& a, const vision::DetectionResult& b) {
  if (a.landmarks.size() != b.landmarks.size()) return 1e9;
  double m = 0;
  for (std::size_t i = 0; i < a.landmarks.size(); ++i) {
    for (std::size_t k = 0; k < 4; ++k) {
      m = std::max({m, std::abs(a.landmarks[i].corners_px[k].x - b.landmarks[i].corners_px[k].x),
                    std::abs(a.landmarks[i].corners_px[k].y - b.landmarks[i].corners_px[k].y)});
    }
  }
  return m;
}

TEST(ImageCorpus, EveryFileIsAFrameOrAClearErrorOnTheDaemonPath) {
  // Interleave the scene frame between corpus files: every size change comes back to it.
  const std::string scene = (kCorpus / "scene_1920x1080_420.jpg").string();
  std::vector<std::string> files;
  for (const auto& f : corpus()) {
    files.push_back(f);
    files.push_back(scene);
  }
  auto src = FrameFiles::open(files, {.rate_hz = 0, .loop = false});
  ASSERT_TRUE(src) << src.error().message;
  FrameBuffer buf(1920, 1080);  // the daemon's pool for config/default.yaml's camera
  auto tracking = detector(true), fresh = detector(false);
  std::map<std::string, std::string> errors;
  int frames = 0, last_w = 0, last_h = 0;
  std::string last_name;
  for (const auto& f : files) {
    auto got = (*src)->grab(buf, 1.0);
    const std::string name = fs::path(f).filename().string();
    if (!got) {
      const std::string& m = got.error().message;
      EXPECT_NE(m.find(name), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
      errors[name] = m;
      continue;
    }
    ASSERT_EQ(*got, GrabStatus::frame) << name;
    ++frames;
    const std::string previous = last_name;
    last_name = name;
    // After a size change the tracked state is gone: the frame is searched whole.
    const bool resized = buf.width_px() != last_w || buf.height_px() != last_h;
    last_w = buf.width_px();
    last_h = buf.height_px();
    const vision::DetectionResult& r = tracking.detect(buf.view());
    if (!r.ok) {
      EXPECT_FALSE(r.error.empty()) << name;
    }
    if (f == scene || name.starts_with("scene_")) {
      EXPECT_TRUE(r.ok) << name << ": " << r.error;
      EXPECT_EQ(r.landmarks.size(), 3u) << name;
      if (resized) {
        EXPECT_FALSE(r.tracked) << name << " after " << previous << " (" << buf.width_px() << "x" << buf.height_px() << ")";
        const auto copy = r;
        EXPECT_LE(max_diff(copy, fresh.detect(buf.view())), 0.01) << name;
      }
    } else {
      EXPECT_TRUE(r.landmarks.size() <= 1) << name << ": the corpus crops show one landmark at most";
    }
  }
  EXPECT_EQ((*src)->grab(buf, 1.0).value(), GrabStatus::end);
  // What the daemon refuses, and why (everything else is a frame, PNG named .jpg included).
  const std::map<std::string, std::string> expected{
      {"empty.jpg", "empty"},
      {"empty.png", "empty"},
      {"large_8000x6000.jpg", "does not fit"},
      {"not_an_image.jpg", "not a readable"},
      {"png_chunk_type_newline.png", "not a readable"},
      {"pulley_241x163_411.jpg", "4:1:1"},
      {"pulley_241x163_cmyk.jpg", "CMYK"},
      {"truncated_half.jpg", "JPEG"},
      {"truncated_half.png", "not a readable"},
      {"truncated_header.jpg", "JPEG"},
      {"truncated_progressive.jpg", "JPEG"},
  };
  for (const auto& [name, why] : expected) {
    ASSERT_TRUE(errors.contains(name)) << name << " was accepted";
    EXPECT_NE(errors[name].find(why), std::string::npos) << errors[name];
  }
  for (const auto& [name, m] : errors) EXPECT_TRUE(expected.contains(name)) << "refused: " << m;
  EXPECT_EQ(frames, static_cast<int>(files.size() - errors.size()));
}

}  // namespace
}  // namespace cdpr::io
