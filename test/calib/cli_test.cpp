// `cdpr calibrate ...` end to end: bad input gives one line naming row and column, exit status 2,
// and never a written or overwritten calibration file. Needs the cdpr binary (built by default).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/synthetic_samples.hpp"
#include "calib_support.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::calib {
namespace {

namespace fs = std::filesystem;

const std::string kCdpr = CDPR_BINARY_DIR "/apps/cdpr";

struct CliRun {
  int status = -1;
  std::string out, err;
};

class CalibrateCli : public ::testing::Test {
 protected:
  const cdpr::test::TempDir tmp{"cdpr_cli_"};
  const fs::path dir = tmp.path();
  void SetUp() override { ASSERT_TRUE(fs::exists(kCdpr)) << "build the cdpr target first: " << kCdpr; }

  static std::string slurp(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }
  CliRun run(const std::string& args) {
    const std::string cmd = kCdpr + " " + args + " > '" + (dir / "stdout").string() + "' 2> '" +
                            (dir / "stderr").string() + "'";
    const int raw = std::system(cmd.c_str());
    CliRun r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(dir / "stdout");
    r.err = slurp(dir / "stderr");
    return r;
  }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  }
  // A good data set of 30 planned poses from a true robot.
  std::string good_csv() {
    const Config nominal = test::nominal_config();
    const RobotModel m = *RobotModel::create(nominal.robot, nominal.drives);
    const auto truth = test::make_true_robot(nominal, 77, Eigen::Vector2d(470, 450));
    const auto poses = *plan_calibration_poses(m, nominal.calibration, 30, false);
    SyntheticOptions so;
    so.camera_noise_mm = 0.1;
    return format_samples_csv(make_synthetic_samples(truth.model, poses, so).samples);
  }
  // The good data set with one field of one data row replaced.
  std::string good_csv_with(int row, int column, const std::string& value) {
    std::istringstream in(good_csv());
    std::string line, out;
    for (int n = -1; std::getline(in, line); ++n) {
      if (n == row) {
        std::vector<std::string> fields;
        std::stringstream ls(line);
        for (std::string f; std::getline(ls, f, ',');) fields.push_back(f);
        fields[static_cast<std::size_t>(column)] = value;
        line.clear();
        for (std::size_t k = 0; k < fields.size(); ++k) {
          if (k) line.push_back(',');
          line.append(fields[k]);
        }
      }
      out.append(line);
      out.push_back('\n');
    }
    return out;
  }
  // Geometry calibration must fail with exit 2, one line, and leave `existing` alone.
  void expect_refused(const std::string& csv, const std::string& message_part) {
    const std::string out = (dir / "cal.yaml").string();
    write("cal.yaml", "previous: calibration\n");
    const CliRun r = run("calibrate geometry --config " CDPR_SOURCE_DIR "/config/default.yaml --samples '" +
                      write("s.csv", csv) + "' --out '" + out + "'");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(message_part), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(slurp(out), "previous: calibration\n");
    int files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.path().filename().string().starts_with("cal.yaml") ? 1 : 0;
    EXPECT_EQ(files, 1) << "no temporary or new calibration file";
  }
};

TEST_F(CalibrateCli, GoodSamplesWriteALoadableCalibration) {
  const std::string out = (dir / "cal.yaml").string();
  const CliRun r = run("calibrate geometry --config " CDPR_SOURCE_DIR "/config/default.yaml --samples '" +
                    write("s.csv", good_csv()) + "' --out '" + out + "'");
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("\"usable\":true"), std::string::npos) << r.out;
  EXPECT_NE(slurp(out).find("fit:\n  usable: true"), std::string::npos);
}

TEST_F(CalibrateCli, MissingColumn) {
  expect_refused("steps_1,steps_2,steps_3,x_mm,y_mm\n1,2,3,4,5\n", "s.csv:1: missing column steps_4");
}

TEST_F(CalibrateCli, TextInANumber) {
  expect_refused(good_csv_with(1, 0, "x12"), "row 1, column steps_1: expected an integer number of steps");
}

TEST_F(CalibrateCli, NanAndInfinity) {
  expect_refused(good_csv_with(2, 5, "nan"), "row 2, column y_mm: not a finite number");
  expect_refused(good_csv_with(3, 4, "-inf"), "row 3, column x_mm: not a finite number");
}

TEST_F(CalibrateCli, FewerSamplesThanParameters) {
  std::string csv = "steps_1,steps_2,steps_3,steps_4,x_mm,y_mm\n";
  for (int k = 0; k < 8; ++k) csv += std::to_string(1000 * k) + ",0,0,0,400,400\n";
  expect_refused(csv, "8 samples for 16 geometry parameters");
}

TEST_F(CalibrateCli, AllSamplesAtOnePose) {
  std::string csv = "steps_1,steps_2,steps_3,steps_4,x_mm,y_mm\n";
  for (int k = 0; k < 30; ++k) csv += "100,200,300,400,470.1,450.2\n";
  expect_refused(csv, "all 30 samples are at one pose");
}

TEST_F(CalibrateCli, UnreadableFilesAndBadConfig) {
  expect_refused("", "no header line");
  const CliRun r = run("calibrate geometry --config /nonexistent.yaml --samples x.csv --out '" + (dir / "c.yaml").string() + "'");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(fs::exists(dir / "c.yaml"));
}

TEST_F(CalibrateCli, PlanPrintsFeasiblePoses) {
  const CliRun r = run("calibrate plan --config " CDPR_SOURCE_DIR "/config/default.yaml --count 12");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 12);
  EXPECT_NE(r.out.find("\"pose_mm\""), std::string::npos);
  EXPECT_EQ(run("calibrate plan --config " CDPR_SOURCE_DIR "/config/default.yaml --count 0").status, 2);
}

TEST_F(CalibrateCli, CameraOnMissingImages) {
  const CliRun r = run("calibrate camera --out '" + (dir / "cam.yaml").string() + "' /nonexistent/a.jpg /nonexistent/b.jpg /nonexistent/c.jpg");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("/nonexistent/a.jpg: cannot read the image"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "cam.yaml"));
  EXPECT_EQ(run("calibrate camera --board 9by6 --out x.yaml a b c").status, 2);
}

}  // namespace
}  // namespace cdpr::calib
