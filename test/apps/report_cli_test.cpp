// `cdpr report paths` from the shell: path errors of recorded runs (table on stdout, paths.md,
// paths.png), the approach left out, runs grouped per path; bad input is one line and exit 2.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
const char* kHeader = "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm\n";

std::string row(double t, bool valid, double x, double y, bool planned, double px, double py) {
  char buf[256];
  if (valid && planned) {
    std::snprintf(buf, sizeof buf, "%.3f,%.3f,1,%.4f,%.4f,0.03,0.03,%.4f,%.4f\n", t, t - 0.04, x, y, px, py);
  } else if (valid) {
    std::snprintf(buf, sizeof buf, "%.3f,%.3f,1,%.4f,%.4f,0.03,0.03,,\n", t, t - 0.04, x, y);
  } else {
    std::snprintf(buf, sizeof buf, "%.3f,%.3f,0,,,,,%.4f,%.4f\n", t, t - 0.04, px, py);
  }
  return buf;
}

// A circle 470,450,50 run: an approach from home (planned off the circle: left out), then
// n points whose radial error alternates +e / -e (RMS = max = e), one frame without the effector.
std::string circle_run(double e, int n) {
  std::string s = kHeader;
  for (int i = 0; i < 5; ++i) s += row(0.01 * i, true, 470 + 10.0 * i, 450, true, 470 + 10.0 * i, 450);  // approach
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    const double r = 50 + (i % 2 == 0 ? e : -e);
    s += row(0.1 + 0.03 * i, true, 470 + r * std::cos(a), 450 + r * std::sin(a), true, 470 + 50 * std::cos(a),
             450 + 50 * std::sin(a));
  }
  s += row(9, false, 0, 0, true, 520, 450);
  return s;
}

// A square 470,450,100 run: points 0.5 mm outside the top edge, no planned pose recorded.
std::string square_run() {
  std::string s = kHeader;
  for (int i = 0; i <= 10; ++i) s += row(0.1 * i, true, 420 + 10.0 * i, 399.5, false, 0, 0);
  return s;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p = testing::TempDir() + "/" + name;
  std::ofstream(p) << text;
  return p;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(ReportPathsCli, TableMarkdownAndPlot) {
  const std::string before = write("rep_before.csv", circle_run(1.5, 40));
  const std::string after1 = write("rep_after1.csv", circle_run(0.2, 40));
  const std::string after2 = write("rep_after2.csv", circle_run(0.1, 40));
  const std::string sq = write("rep_square.csv", square_run());
  const std::string out = testing::TempDir() + "/rep_out";
  std::filesystem::remove_all(out);
  const RunResult r = run(cdpr_exe() + " report paths --out " + out + " --title 'Demo run'" +
                          " before-circle=circle:470,450,50:" + before + " after-circle-1=circle:470,450,50:" + after1 +
                          " after-circle-2=circle:470,450,50:" + after2 + " after-square=square:470,450,100:" + sq);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Per run: 40 points (the approach and the unseen frame left out), RMS = max = the offset.
  EXPECT_NE(r.out.find("| before-circle | circle 470,450,50 | 40 | 1.500 | 1.500 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| after-circle-1 | circle 470,450,50 | 40 | 0.200 | 0.200 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| after-square | square 470,450,100 | 11 | 0.500 | 0.500 |"), std::string::npos) << r.out;
  // The two "after" circle runs pooled: RMS sqrt((0.04 + 0.01) / 2), max 0.2.
  char pooled[128];
  std::snprintf(pooled, sizeof pooled, "| **after** (2 runs) | circle 470,450,50 | 80 | %.3f | 0.200 |", std::sqrt(0.025));
  EXPECT_NE(r.out.find(pooled), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("**before**"), std::string::npos) << "a single run is not pooled";

  const std::string md = slurp(out + "/paths.md");
  EXPECT_EQ(md.rfind("# Demo run\n", 0), 0u) << md;
  EXPECT_NE(md.find(r.out), std::string::npos) << "paths.md holds the printed table";
  EXPECT_NE(md.find("paths.png"), std::string::npos);
  EXPECT_NE(md.find("times enlarged"), std::string::npos);

  const cv::Mat png = cv::imread(out + "/paths.png");
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 2 * 600);  // one panel per desired path: circle, square
  EXPECT_GT(png.rows, 600);
}

// A circle run recorded on the simulator: camera-measured 0.3 mm outside, the truth 0.1 mm inside.
TEST(ReportPathsCli, TrueErrorBesideTheCameraMeasuredOneWhenTheRecordingHasTruth) {
  std::string s = "t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm,"
                  "true_x_mm,true_y_mm\n";
  for (int i = 0; i < 20; ++i) {
    const double a = 2 * kPi * i / 20, c = std::cos(a), sn = std::sin(a);
    char buf[256];
    std::snprintf(buf, sizeof buf, "%.3f,%.3f,1,%.4f,%.4f,0.03,0.03,%.4f,%.4f,%.4f,%.4f\n", 0.1 * i, 0.1 * i - 0.04,
                  470 + 50.3 * c, 450 + 50.3 * sn, 470 + 50 * c, 450 + 50 * sn, 470 + 49.9 * c, 450 + 49.9 * sn);
    s += buf;
  }
  const std::string rec = write("rep_truth.csv", s);
  const std::string old = write("rep_no_truth.csv", circle_run(0.2, 20));
  const std::string out = testing::TempDir() + "/rep_truth_out";
  const RunResult r = run(cdpr_exe() + " report paths --out " + out + " sim-circle=circle:470,450,50:" + rec +
                          " old-circle=circle:470,450,50:" + old);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| run | path | points | RMS mm | max mm | true RMS mm | true max mm |"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("| sim-circle | circle 470,450,50 | 20 | 0.300 | 0.300 | 0.100 | 0.100 |"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("| old-circle | circle 470,450,50 | 20 | 0.200 | 0.200 | - | - |"), std::string::npos) << r.out;
  EXPECT_NE(slurp(out + "/paths.md").find("the simulator's truth"), std::string::npos);
}

TEST(ReportPathsCli, BadInputIsOneLineAndExitTwo) {
  const std::string good = write("rep_good.csv", circle_run(0.2, 8));
  const std::string bad = write("rep_bad.csv", std::string(kHeader) + "0.1,0.06,1,470,abc,0.03,0.03,,\n");
  const std::string wrong_header = write("rep_hdr.csv", "x_mm,y_mm\n1,2\n");
  const std::string out = testing::TempDir() + "/rep_bad_out";
  struct Case {
    std::string runs, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"a=circle:470,450,50:" + bad, bad + ":2: column y_mm: expected a number, got 'abc'"},
           {"a=circle:470,450,50:" + wrong_header, wrong_header + ":1: expected the header"},
           {"a=circle:470,450,50:/nonexistent/r.csv", "/nonexistent/r.csv"},
           {"a=circle:470,450:" + good, "expected 3 comma-separated numbers"},
           {"a=circle:470,450,-5:" + good, "a=circle"},
           {"a=blob:1,2,3:" + good, "unknown shape 'blob'"},
           {"circle:470,450,50:" + good, "expected LABEL=SHAPE:ARGS:CSV"},
           {"a=circle:470,450,50:" + good + " a=circle:470,450,50:" + good, "label 'a' given twice"},
       }) {
    const RunResult r = run(cdpr_exe() + " report paths --out " + out + " " + c.runs);
    EXPECT_EQ(r.exit_code, 2) << c.runs << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << c.runs;
    ASSERT_FALSE(r.err.empty()) << c.runs;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
  const RunResult no_out = run(cdpr_exe() + " report paths a=circle:470,450,50:" + good);
  EXPECT_EQ(no_out.exit_code, 2);
}

TEST(ReportPathsCli, RunWithoutUsablePointsExitsOne) {
  const std::string empty = write("rep_empty.csv", kHeader);
  const std::string good = write("rep_good2.csv", circle_run(0.2, 8));
  const std::string out = testing::TempDir() + "/rep_empty_out";
  const RunResult r = run(cdpr_exe() + " report paths --out " + out + " a=circle:470,450,50:" + good +
                          " b=circle:470,450,50:" + empty);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("| b | circle 470,450,50 | 0 | - | - |"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("b: no measured point"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(out + "/paths.png"));
}

}  // namespace
}  // namespace cdpr::test
