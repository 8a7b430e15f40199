// `cdpr scan calibrate-plane|calibrate-axis|reconstruct` as a user runs them, on scans rendered
// by `cdpr sim render-scan`: one good run each (exit 0, the outputs there), and the bad inputs
// (a missing image, a plan that does not match the images, a board not found, a view with no
// trace): one line on stderr, exit 2, nothing written (no output, no partial folder left).
#include <gtest/gtest.h>

#include <filesystem>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "run_program.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;

class ScanCli : public ::testing::Test {
 protected:
  // Rendered once: a board, a cylinder (1 x 8), a connector (2 x 8); the plane and axis files.
  static void SetUpTestSuite() {
    dir_ = new TempDir("cdpr-scan-cli-");
    const std::string d = dir_->path().string();
    ok_ = run(cdpr_exe() + " sim render-scan --board --out " + d + "/board").exit_code == 0 &&
          run(cdpr_exe() + " sim render-scan --solid cylinder --sections 1 --views 8 --first-offset-mm 12 --out " + d + "/cyl")
                  .exit_code == 0 &&
          run(cdpr_exe() + " sim render-scan --solid connector --sections 2 --views 8 --first-offset-mm 8 --out " + d + "/conn")
                  .exit_code == 0;
    if (ok_) plane_ = run(cdpr_exe() + " scan calibrate-plane --out " + d + "/plane.yaml " + d + "/board/board.png");
    if (ok_ && plane_.exit_code == 0) {
      axis_ = run(cdpr_exe() + " scan calibrate-axis --plane " + d + "/plane.yaml --plan " + d + "/cyl/PLAN.csv --out " + d +
                  "/axis.yaml " + d + "/cyl/*.png");
    }
  }
  static void TearDownTestSuite() { delete dir_; }

  static std::string p(const std::string& name) { return (dir_->path() / name).string(); }
  static std::string reconstruct(const std::string& out, const std::string& images, const std::string& plan = "conn/PLAN.csv") {
    return cdpr_exe() + " scan reconstruct --plane " + p("plane.yaml") + " --axis " + p("axis.yaml") + " --plan " + p(plan) +
           " --out " + p(out) + " " + images;
  }
  // A refusal: exit 2, one line on stderr (naming `what`), nothing at `out` and no partial folder.
  static void expect_refused(const RunResult& r, const std::string& what, const std::string& out) {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(p(out))) << out;
    for (const auto& e : fs::directory_iterator(dir_->path())) EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos);
  }

  static TempDir* dir_;
  static bool ok_;
  static RunResult plane_, axis_;
};

TempDir* ScanCli::dir_ = nullptr;
bool ScanCli::ok_ = false;
RunResult ScanCli::plane_, ScanCli::axis_;

TEST_F(ScanCli, CalibratePlaneFindsTheBoard) {
  ASSERT_TRUE(ok_);
  ASSERT_EQ(plane_.exit_code, 0) << plane_.err;
  const auto j = nlohmann::json::parse(plane_.out);
  EXPECT_EQ(j["corners"], 117);
  EXPECT_LT(j["reprojection_rms_mm"].get<double>(), 0.01);
  EXPECT_TRUE(fs::exists(p("plane.yaml")));
}

TEST_F(ScanCli, CalibratePlaneBadInput) {
  ASSERT_TRUE(ok_);
  expect_refused(run(cdpr_exe() + " scan calibrate-plane --out " + p("p2.yaml") + " " + p("board/none.png")), "none.png", "p2.yaml");
  // A scan image has no board.
  expect_refused(run(cdpr_exe() + " scan calibrate-plane --out " + p("p2.yaml") + " " + p("cyl/scan_000_00.png")), "scan_000_00.png",
                 "p2.yaml");
}

TEST_F(ScanCli, CalibrateAxisMeasuresTheCylinder) {
  ASSERT_TRUE(ok_);
  ASSERT_EQ(axis_.exit_code, 0) << axis_.err;
  const auto j = nlohmann::json::parse(axis_.out);
  EXPECT_NEAR(j["radius_mm"].get<double>(), 21.5, 0.01);
  EXPECT_EQ(j["views"].size(), 8u);
}

TEST_F(ScanCli, CalibrateAxisBadInput) {
  ASSERT_TRUE(ok_);
  const std::string head = cdpr_exe() + " scan calibrate-axis --plane " + p("plane.yaml") + " --plan " + p("cyl/PLAN.csv") + " --out " +
                           p("a2.yaml") + " ";
  // A plan row without its image, and an image not in the plan.
  expect_refused(run(head + p("cyl/scan_000_0[0-6].png")), "scan_000_07.png", "a2.yaml");
  expect_refused(run(head + p("cyl/*.png") + " " + p("conn/scan_001_00.png")), "not in the plan", "a2.yaml");
  expect_refused(run(head + p("cyl/scan_000_0[0-6].png") + " " + p("gone/scan_000_07.png")), "gone/scan_000_07.png: no such file",
                 "a2.yaml");
}

TEST_F(ScanCli, ReconstructWritesTheWholeFolder) {
  ASSERT_TRUE(ok_);
  ASSERT_EQ(axis_.exit_code, 0);
  const auto r = run(reconstruct("rec", p("conn/*.png")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sections"].size(), 2u);
  EXPECT_TRUE(j["watertight"].get<bool>());
  for (const char* f : {"sections.csv", "mesh.stl", "mesh.ply", "report.md", "segments.png", "profile.png", "stack.png"}) {
    EXPECT_GT(fs::file_size(p(std::string("rec/") + f)), 100u) << f;
  }
  // The STL's size is its triangle count's.
  std::ifstream stl(p("rec/mesh.stl"), std::ios::binary);
  char head[84];
  stl.read(head, 84);
  std::uint32_t n = 0;
  std::memcpy(&n, head + 80, 4);
  EXPECT_EQ(n, j["triangles"].get<std::uint32_t>());
  EXPECT_EQ(fs::file_size(p("rec/mesh.stl")), 84u + 50u * n);
}

TEST_F(ScanCli, ReconstructBadInput) {
  ASSERT_TRUE(ok_);
  ASSERT_EQ(axis_.exit_code, 0);
  // A missing image, a plan row without its image, an image not in the plan.
  expect_refused(run(reconstruct("bad", p("conn/scan_000_*.png") + " " + p("conn/scan_001_0[0-6].png") + " " + p("gone/scan_001_07.png"))),
                 "gone/scan_001_07.png: no such file", "bad");
  expect_refused(run(reconstruct("bad", p("conn/scan_000_*.png"))), "scan_001_00.png", "bad");
  expect_refused(run(reconstruct("bad", p("conn/*.png") + " " + p("board/board.png"))), "board.png is not in the plan", "bad");
  // A view with no trace: one image dark.
  fs::create_directories(p("dark"));
  for (const auto& e : fs::directory_iterator(p("conn"))) {
    if (e.is_regular_file()) fs::copy_file(e.path(), p("dark") / e.path().filename());
  }
  cv::imwrite(p("dark/scan_001_03.png"), cv::Mat(582, 752, CV_8UC1, cv::Scalar(6)));
  expect_refused(run(reconstruct("bad", p("dark/*.png"), "dark/PLAN.csv")), "scan_001_03.png: no laser trace", "bad");
  // The output folder must be new or empty.
  fs::create_directories(p("full"));
  std::ofstream(p("full/x")) << "x";
  const auto r = run(reconstruct("full", p("conn/*.png")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not empty"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(p("full/report.md")));
}

}  // namespace
}  // namespace cdpr::test
