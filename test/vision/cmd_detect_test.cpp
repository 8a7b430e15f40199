// `cdpr detect` end to end (DESIGN.md contract): JSON Lines fields, corner order, exit 0 when
// every image was read (even with nothing found), exit 2 with a one-line reason for bad
// arguments or unreadable input, overlays written per image. Needs the `cdpr` target built.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <sys/wait.h>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "synth.hpp"

namespace cdpr::vision {
namespace {

const std::string kCdpr = std::string(CDPR_BINARY_DIR) + "/apps/cdpr";
const std::string kFrames = std::string(CDPR_SOURCE_DIR) + "/data/frames/";

struct CliRun {
  int status;
  std::string out, err;
};

CliRun run(const std::string& args) {
  const std::string err_file = ::testing::TempDir() + "cdpr_detect_err.txt";
  const std::string cmd = kCdpr + " detect " + args + " 2>" + err_file;
  CliRun r{-1, "", ""};
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream e(err_file);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  return r;
}

class CmdDetect : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(std::filesystem::exists(kCdpr)) << kCdpr << " missing: build the cdpr target"; }
};

TEST_F(CmdDetect, JsonLinesContract) {
  const std::string ov = ::testing::TempDir() + "ov.png";
  const CliRun r = run("--config " + kFrames + "clean.yaml --overlay " + ov + " " + kFrames + "clean_00.jpg " + kFrames +
                    "clean_01.jpg");
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    for (const char* k : {"image", "ok", "error", "landmarks", "effector", "mode", "time_ms"}) EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j["ok"].get<bool>());
    EXPECT_TRUE(j["error"].is_null());
    EXPECT_EQ(j["mode"], "similarity");
    ASSERT_EQ(j["landmarks"].size(), 3u);
    for (const auto& l : j["landmarks"]) {
      const auto& c = l["corners_px"];
      ASSERT_EQ(c.size(), 4u);
      // top-left, top-right, bottom-right, bottom-left
      EXPECT_LT(c[0][0].get<double>(), c[1][0].get<double>());
      EXPECT_LT(c[1][1].get<double>(), c[2][1].get<double>());
      EXPECT_GT(c[2][0].get<double>(), c[3][0].get<double>());
      // Fit quality per side (top, right, bottom, left): a clean frame keeps dozens of edge
      // profiles per side, their points within a few 0.01 px of the line (an axis-aligned side of
      // a clean JPEG can be exact: its blocks repeat along it).
      const auto& q = l["quality"];
      ASSERT_EQ(q["profiles_per_side"].size(), 4u);
      ASSERT_EQ(q["edge_rms_px"].size(), 4u);
      ASSERT_EQ(q["luma_profiles_per_side"].size(), 4u);
      for (int k = 0; k < 4; ++k) {
        EXPECT_GE(q["profiles_per_side"][k].get<int>(), 20) << l["name"];
        EXPECT_GE(q["edge_rms_px"][k].get<double>(), 0.0);
        EXPECT_LT(q["edge_rms_px"][k].get<double>(), 0.3) << l["name"];
      }
    }
    EXPECT_EQ(j["effector"]["position_mm"].size(), 2u);
    EXPECT_EQ(j["effector"]["sigma_mm"].size(), 2u);
    ++n;
  }
  EXPECT_EQ(n, 2);
  EXPECT_TRUE(std::filesystem::exists(::testing::TempDir() + "ov_0.png"));
  EXPECT_TRUE(std::filesystem::exists(::testing::TempDir() + "ov_1.png"));
}

TEST_F(CmdDetect, NothingFoundIsExitZero) {
  const std::string png = ::testing::TempDir() + "green.png";
  cv::imwrite(png, test::finish(test::background(640, 480), 0, 1, 1));
  const CliRun r = run(png);
  EXPECT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ(j["error"], "no red landmark found");
  EXPECT_TRUE(j["effector"].is_null());
}

TEST_F(CmdDetect, BadInputIsExitTwoWithOneLine) {
  const std::string trunc = ::testing::TempDir() + "trunc.jpg";
  {
    std::ifstream in(kFrames + "clean_00.jpg", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(trunc, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  }
  const std::string gray = ::testing::TempDir() + "gray.png";
  cv::imwrite(gray, cv::Mat(64, 64, CV_8UC1, cv::Scalar(100)));
  const std::string empty = ::testing::TempDir() + "empty.jpg";
  std::ofstream(empty).close();
  for (const std::string& f : {trunc, gray, empty, std::string("/nonexistent/x.jpg")}) {
    SCOPED_TRACE(f);
    const CliRun r = run(f);
    EXPECT_EQ(r.status, 2);
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;  // exactly one line
  }
  EXPECT_EQ(run("").status, 2);
  EXPECT_EQ(run("--config /nonexistent.yaml " + kFrames + "clean_00.jpg").status, 2);
}

}  // namespace
}  // namespace cdpr::vision
