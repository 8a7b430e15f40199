// The stored frame set (data/frames) against the code that generates it, so neither can drift
// silently, and against the contract the detection tests rely on.
#include "cdpr/sim/scene_frameset.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/config/config.hpp"

namespace cdpr::sim {
namespace {

const std::string kDir = std::string(CDPR_SOURCE_DIR) + "/data/frames";

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<nlohmann::json> stored_truth() {
  std::vector<nlohmann::json> out;
  std::ifstream f(kDir + "/truth.jsonl");
  std::string line;
  while (std::getline(f, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

void expect_json_near(const nlohmann::json& a, const nlohmann::json& b, const std::string& where) {
  ASSERT_EQ(a.type(), b.type()) << where;
  if (a.is_number()) {
    EXPECT_NEAR(a.get<double>(), b.get<double>(), 1e-9) << where;
  } else if (a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (std::size_t i = 0; i < a.size(); ++i) expect_json_near(a[i], b[i], where + "[" + std::to_string(i) + "]");
  } else if (a.is_object()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (auto it = a.begin(); it != a.end(); ++it) {
      ASSERT_TRUE(b.contains(it.key())) << where << "." << it.key();
      expect_json_near(it.value(), b[it.key()], where + "." + it.key());
    }
  } else {
    EXPECT_EQ(a, b) << where;
  }
}

TEST(SceneFrameSet, HoldsTheContractedCategoriesAndFiles) {
  const auto truth = stored_truth();
  ASSERT_GE(truth.size(), 35u);
  std::map<std::string, int> per_category;
  std::uintmax_t total_bytes = 0;
  for (const auto& j : truth) {
    per_category[j["category"].get<std::string>()]++;
    const std::string path = kDir + "/" + j["image"].get<std::string>();
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    total_bytes += std::filesystem::file_size(path);
    EXPECT_EQ(j["image"].get<std::string>().rfind(j["category"].get<std::string>() + "_", 0), 0u);
    const auto& lms = j["landmarks"];
    EXPECT_EQ(lms.back()["name"], "effector");
    EXPECT_EQ(lms.back()["size_mm"].get<double>(), 111.0);
    if (j["category"] == kRandomCategory) {
      // Random scenes: their own JPEG quality; the tilted camera's scenes show four pulleys.
      EXPECT_GE(j["jpeg_quality"].get<int>(), 70);
      EXPECT_LE(j["jpeg_quality"].get<int>(), 95);
      EXPECT_TRUE(lms.size() == 3u || lms.size() == 5u);
      continue;
    }
    EXPECT_EQ(j["jpeg_quality"].get<int>(), j["category"] == "noisy" ? 70 : 85);
    EXPECT_EQ(lms.size(), j["category"] == "tilt" ? 5u : 3u);
  }
  for (const auto& c : frame_set_categories()) EXPECT_GE(per_category[c], 5) << c;
  EXPECT_EQ(per_category[kRandomCategory], kRandomFrames);
  EXPECT_EQ(per_category.size(), 8u);
  EXPECT_LT(total_bytes, 6u * 1024 * 1024) << "the set must stay small enough for git";
}

TEST(SceneFrameSet, StoredTruthIsWhatTheCodeGenerates) {
  const auto stored = stored_truth();
  auto entries = frame_set();
  ASSERT_TRUE(entries) << entries.error().message;
  ASSERT_EQ(stored.size(), entries->size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    const FrameSetEntry& e = (*entries)[i];
    auto t = scene_truth(e.spec, e.effector_mm);
    ASSERT_TRUE(t) << e.image << ": " << t.error().message;
    expect_json_near(nlohmann::json::parse(truth_json_line(e, *t)), stored[i], e.image);
  }
}

TEST(SceneFrameSet, StoredFrameIsWhatTheRendererDraws) {
  auto entries = frame_set();
  ASSERT_TRUE(entries);
  // One frame of the hardest-to-draw category (distractors and crossing cables on everything).
  const FrameSetEntry* e = nullptr;
  for (const auto& x : *entries) {
    if (x.image == "distractors_01.jpg") e = &x;
  }
  ASSERT_NE(e, nullptr);
  auto frame = render_scene(e->spec, e->effector_mm);
  ASSERT_TRUE(frame);
  auto bytes = encode_jpeg(frame->image, e->jpeg_quality);
  ASSERT_TRUE(bytes);
  const std::string stored = read_text(kDir + "/" + e->image);
  const cv::Mat a = cv::imdecode(*bytes, cv::IMREAD_COLOR);
  const cv::Mat b = cv::imdecode(std::vector<std::uint8_t>(stored.begin(), stored.end()), cv::IMREAD_COLOR);
  ASSERT_FALSE(b.empty());
  ASSERT_EQ(a.size(), b.size());
  // Bit-identical on the machine that recorded it; a different compiler may round a few
  // floating-point values differently, which moves single pixels by a DN or two at most.
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_LT(cv::mean(diff)[0], 0.05);
  double worst = 0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 8.0);
}

TEST(SceneFrameSet, ConfigsLoadAndDescribeTheScene) {
  const auto stored = stored_truth();
  auto entries = frame_set();
  ASSERT_TRUE(entries);
  for (const auto& category : frame_set_categories()) {
    const FrameSetEntry* e = nullptr;
    for (const auto& x : *entries) {
      if (x.category == category && e == nullptr) e = &x;
    }
    ASSERT_NE(e, nullptr);
    const std::string path = kDir + "/" + category + ".yaml";
    EXPECT_EQ(read_text(path), category_config_yaml(category, e->spec)) << path;
    const Config cfg = load_config(path);
    ASSERT_EQ(cfg.vision.fixed_landmarks.size(), e->spec.fixed_landmarks.size());
    for (std::size_t i = 0; i < cfg.vision.fixed_landmarks.size(); ++i) {
      EXPECT_EQ(cfg.vision.fixed_landmarks[i].name, e->spec.fixed_landmarks[i].name);
      EXPECT_EQ(cfg.vision.fixed_landmarks[i].size_mm, e->spec.fixed_landmarks[i].size_mm);
      EXPECT_EQ(cfg.vision.fixed_landmarks[i].center_mm, e->spec.fixed_landmarks[i].center_mm);
    }
    EXPECT_EQ(cfg.vision.effector_size_mm, 111.0);
    EXPECT_EQ(cfg.vision.effector_plane_offset_mm, category == "parallax" ? -25.0 : 0.0);
    const std::string k = category_intrinsics_file(category);
    if (category == "distortion" || category == "parallax") {
      ASSERT_FALSE(cfg.camera.intrinsics_file.empty()) << category;
      cv::FileStorage fs(cfg.camera.intrinsics_file, cv::FileStorage::READ);
      ASSERT_TRUE(fs.isOpened()) << cfg.camera.intrinsics_file;
      cv::Mat m, d;
      fs["camera_matrix"] >> m;
      fs["distortion_coefficients"] >> d;
      EXPECT_EQ(static_cast<int>(fs["image_width"]), 1920);
      EXPECT_EQ(static_cast<int>(fs["image_height"]), 1080);
      const auto& ki = e->spec.camera;
      EXPECT_EQ(m.at<double>(0, 0), ki.fx_px);
      EXPECT_EQ(m.at<double>(1, 1), ki.fy_px);
      EXPECT_EQ(m.at<double>(0, 2), ki.cx_px);
      EXPECT_EQ(m.at<double>(1, 2), ki.cy_px);
      ASSERT_EQ(d.total(), 5u);
      for (int i = 0; i < 5; ++i) EXPECT_EQ(d.at<double>(i), ki.distortion[static_cast<std::size_t>(i)]);
    } else {
      EXPECT_TRUE(cfg.camera.intrinsics_file.empty()) << category;
      EXPECT_FALSE(e->spec.camera.has_distortion()) << category << " would need its intrinsics given";
    }
  }
}

// Each random scene's own config: what the code writes, loadable, its intrinsics where its
// condition gives them (the file holds the scene's camera), the dim threshold in dim light.
TEST(SceneFrameSet, RandomScenesHaveTheirOwnConfigs) {
  auto entries = frame_set();
  ASSERT_TRUE(entries);
  int n = 0;
  for (const auto& e : *entries) {
    if (e.category != kRandomCategory) continue;
    ++n;
    const std::string path = kDir + "/" + e.config;
    EXPECT_EQ(read_text(path), entry_config_yaml(e)) << path;
    const Config cfg = load_config(path);
    EXPECT_EQ(cfg.vision.fixed_landmarks.size(), e.spec.fixed_landmarks.size()) << path;
    EXPECT_EQ(cfg.vision.effector_plane_offset_mm, e.spec.effector_plane_offset_mm) << path;
    EXPECT_EQ(cfg.vision.excess_red_threshold, e.condition == "dim_gradient" ? 20 : 38) << path;
    if (e.intrinsics_file.empty()) {
      EXPECT_TRUE(cfg.camera.intrinsics_file.empty()) << path;
      EXPECT_FALSE(e.spec.camera.has_distortion()) << path;
      continue;
    }
    cv::FileStorage fs(cfg.camera.intrinsics_file, cv::FileStorage::READ);
    ASSERT_TRUE(fs.isOpened()) << cfg.camera.intrinsics_file;
    cv::Mat m, d;
    fs["camera_matrix"] >> m;
    fs["distortion_coefficients"] >> d;
    EXPECT_EQ(m.at<double>(0, 0), e.spec.camera.fx_px);
    EXPECT_EQ(m.at<double>(1, 1), e.spec.camera.fy_px);
    ASSERT_EQ(d.total(), 5u);
    for (int i = 0; i < 5; ++i) EXPECT_EQ(d.at<double>(i), e.spec.camera.distortion[static_cast<std::size_t>(i)]);
  }
  EXPECT_EQ(n, kRandomFrames);
}

TEST(SceneFrameSet, RejectsUnknownCategoryAndBadCounts) {
  auto bad = category_spec("sunny", 0);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("sunny"), std::string::npos);
  EXPECT_FALSE(category_spec("clean", -1));
  EXPECT_FALSE(frame_set(0));
  EXPECT_FALSE(frame_set(101));
  EXPECT_FALSE(write_frame_set("/proc/no-such-dir/frames", 1));
}

}  // namespace
}  // namespace cdpr::sim
