// `cdpr detect` on every image a user can give: odd-sized JPEGs in one batch (they corrupted
// the heap once), the whole image fuzz corpus in one batch (each refused file is one line on
// stderr naming it, every other file gets its JSON line, exit 2 at the end), and the OpenCV
// sample photos (opencv-doc): no crash, no false landmark, each refusal with its reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;
const std::string kSrc = CDPR_SOURCE_DIR;
const std::string kDetect = cdpr_exe() + " detect --config " + kSrc + "/config/default.yaml";
const fs::path kCorpus = fs::path(kSrc) / "fuzz/corpus/image";
const fs::path kPhotos = "/usr/share/doc/opencv-doc/examples/data";

std::vector<nlohmann::json> lines(const std::string& out) {
  std::vector<nlohmann::json> v;
  std::istringstream in(out);
  std::string l;
  while (std::getline(in, l)) v.push_back(nlohmann::json::parse(l));
  return v;
}

std::vector<std::string> images_in(const fs::path& dir) {
  std::vector<std::string> v;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png") v.push_back(e.path().string());
  }
  std::sort(v.begin(), v.end());
  return v;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += " '" + x + "'";
  return s;
}

// A refused image: its JSON line says why, naming the file, and stderr has the same line.
bool refused(const nlohmann::json& j, const std::string& err) {
  if (j["ok"].get<bool>() || !j["error"].is_string()) return false;
  const std::string e = j["error"].get<std::string>();
  const std::string image = j["image"].get<std::string>();
  if (e.rfind(image + ": ", 0) != 0) return false;  // detector verdicts do not start with the path
  EXPECT_NE(err.find("cdpr: " + e + "\n"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
  return true;
}

TEST(DetectCli, OddSizedJpegsInOneBatch) {
  const std::string odd = (kCorpus / "odd_613x459_420.jpg").string();
  const std::string clean = kSrc + "/data/frames/clean_00.jpg";
  const std::string scene = (kCorpus / "scene_1917x1077_420.jpg").string();
  const std::vector<std::vector<std::string>> batches{{odd, odd, odd}, {clean, odd}, {scene, clean}};
  for (const auto& batch : batches) {
    const std::string args = join(batch);  // (GCC 12 warns falsely on chained string + here)
    const RunResult r = run(kDetect + args);
    ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    const auto js = lines(r.out);
    ASSERT_GE(js.size(), 2u);
    for (const auto& j : js) EXPECT_FALSE(refused(j, r.err)) << j.dump();
  }
  // The whole frame and its odd crop both show every landmark (positions on identical pixels
  // are compared in test/io/odd_size_test.cpp; these two were encoded separately).
  const RunResult r = run(kDetect + join({clean, scene}));
  const auto js = lines(r.out);
  ASSERT_EQ(js.size(), 2u);
  ASSERT_EQ(js[0]["landmarks"].size(), 3u);
  ASSERT_EQ(js[1]["landmarks"].size(), 3u);
}

TEST(DetectCli, WholeCorpusInOneBatch) {
  const auto files = images_in(kCorpus);
  ASSERT_GE(files.size(), 30u);
  const RunResult r = run(kDetect + join(files));
  ASSERT_EQ(r.exit_code, 2) << r.err;  // some files are refused; the batch still ran to the end
  const auto js = lines(r.out);
  ASSERT_EQ(js.size(), files.size()) << r.err;
  std::map<std::string, std::string> why;
  for (std::size_t i = 0; i < js.size(); ++i) {
    const std::string name = fs::path(files[i]).filename().string();
    EXPECT_EQ(js[i]["image"], files[i]);
    if (refused(js[i], r.err)) {
      why[name] = js[i]["error"].get<std::string>();
    } else if (name.starts_with("scene_")) {
      EXPECT_TRUE(js[i]["ok"].get<bool>()) << name << ": " << js[i]["error"];
      EXPECT_EQ(js[i]["landmarks"].size(), 3u) << name;
    }
  }
  // Refused, and why; everything else is measured (odd and tiny sizes, 8000x6000, 4:2:2,
  // 4:4:0, 4:4:4, progressive, arithmetic, restart markers, 16-bit, alpha and palette PNGs, a
  // PNG named .jpg).
  const std::map<std::string, std::string> expected{
      {"empty.jpg", "empty file"},
      {"empty.png", "empty file"},
      {"not_an_image.jpg", "not a readable image"},
      {"png_chunk_type_newline.png", "truncated PNG"},
      {"pulley_241x163_411.jpg", "4:1:1"},
      {"pulley_241x163_cmyk.jpg", "CMYK"},
      {"pulley_241x163_gray.jpg", "grayscale"},
      {"pulley_241x163_gray.png", "grayscale"},
      {"truncated_half.jpg", "JPEG"},
      {"truncated_half.png", "truncated PNG"},
      {"truncated_header.jpg", "JPEG"},
      {"truncated_progressive.jpg", "JPEG"},
  };
  for (const auto& [name, reason] : expected) {
    ASSERT_TRUE(why.contains(name)) << name << " was not refused";
    EXPECT_NE(why[name].find(reason), std::string::npos) << why[name];
  }
  for (const auto& [name, e] : why) EXPECT_TRUE(expected.contains(name)) << e;
  // Nothing else on stderr: one line per refused file.
  EXPECT_EQ(static_cast<std::size_t>(std::count(r.err.begin(), r.err.end(), '\n')), expected.size()) << r.err;
}

TEST(DetectCli, OpenCvSamplePhotos) {
  ASSERT_TRUE(fs::is_directory(kPhotos)) << kPhotos << " missing: scripts/setup-deps installs opencv-doc";
  const auto files = images_in(kPhotos);
  ASSERT_GE(files.size(), 80u);
  const RunResult r = run(kDetect + join(files));
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 2) << "exit " << r.exit_code << "\n" << r.err;
  const auto js = lines(r.out);
  ASSERT_EQ(js.size(), files.size()) << r.err;
  int measured = 0, refusals = 0;
  std::map<std::string, int> reasons;
  for (std::size_t i = 0; i < js.size(); ++i) {
    EXPECT_EQ(js[i]["image"], files[i]);
    // No photo shows a landmark (fruit, cards, logos, a baboon): none may be reported.
    EXPECT_TRUE(js[i]["landmarks"].empty()) << js[i].dump();
    EXPECT_TRUE(js[i]["effector"].is_null()) << js[i].dump();
    if (refused(js[i], r.err)) {
      ++refusals;
      const std::string e = js[i]["error"].get<std::string>();
      ++reasons[e.substr(e.find(": ") + 2)];
    } else {
      ++measured;
    }
  }
  EXPECT_EQ(r.exit_code, refusals > 0 ? 2 : 0);
  EXPECT_EQ(static_cast<std::size_t>(std::count(r.err.begin(), r.err.end(), '\n')), static_cast<std::size_t>(refusals))
      << r.err;
  std::printf("opencv-doc photos: %zu files, %d measured, %d refused, 0 false landmarks\n", files.size(), measured,
              refusals);
  for (const auto& [reason, n] : reasons) std::printf("  refused %d: %s\n", n, reason.c_str());
  RecordProperty("measured", measured);
  RecordProperty("refused", refusals);
}

}  // namespace
}  // namespace cdpr::test
