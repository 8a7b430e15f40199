// The calibration file is what the config loader reads, and it is replaced atomically.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cdpr/calib/calibration_file.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/synthetic_samples.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "calib_support.hpp"
#include "support/temp_dir.hpp"

namespace cdpr::calib {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(CalibrationFile, LoadConfigAppliesTheEstimatedGeometry) {
  const Config nominal = test::nominal_config();
  const RobotModel nominal_model = *RobotModel::create(nominal.robot, nominal.drives);
  const auto truth = test::make_true_robot(nominal, 21, Eigen::Vector2d(350, 500));
  CalibrationConfig cal;
  cal.camera_sigma_mm = 0.1;
  cal.cable_sigma_mm = 0.003;
  const auto poses = *plan_calibration_poses(nominal_model, cal, 24, false);
  auto r = calibrate_geometry(nominal.robot, nominal.drives, cal, make_synthetic_samples(truth.model, poses, {}).samples);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->usable) << r->message;
  auto text = format_calibration_yaml(*r);
  ASSERT_TRUE(text.has_value()) << text.error().message;

  const cdpr::test::TempDir dir("cdpr_calib_file_");
  ASSERT_TRUE(write_file_atomically((dir.path() / "cal.yaml").string(), *text).has_value());
  std::string main = slurp(CDPR_SOURCE_DIR "/config/default.yaml");
  const std::string key = "calibration_file: \"\"";
  ASSERT_NE(main.find(key), std::string::npos);
  main.replace(main.find(key), key.size(), "calibration_file: cal.yaml");
  std::ofstream(dir.path() / "main.yaml") << main;

  const Config loaded = load_config((dir.path() / "main.yaml").string());
  for (int i = 0; i < kCables; ++i) {
    EXPECT_EQ(loaded.robot.anchors_mm[i], r->robot.anchors_mm[i]);  // shortest round-trip numbers
    EXPECT_EQ((*loaded.drives.effective_diameter_mm)[i], (*r->drives.effective_diameter_mm)[i]);
    EXPECT_EQ((*loaded.drives.length_at_zero_steps_mm)[i], (*r->drives.length_at_zero_steps_mm)[i]);
  }
  // The model built from the loaded config is the true robot (to calibration accuracy).
  const RobotModel m = *RobotModel::create(loaded.robot, loaded.drives);
  for (const auto& q : poses) {
    const MotorSteps s = truth.model.steps_for_pose(q);
    EXPECT_LT((m.forward(m.lengths_for_steps(s)).pose_mm - q).norm(), 0.2);
  }
  // fit: and sigma: are there for people and tools.
  EXPECT_NE(text->find("fit:\n  usable: true\n"), std::string::npos);
  EXPECT_NE(text->find("  rejected_rows: []\n"), std::string::npos);
  EXPECT_NE(text->find("sigma:\n  robot:\n    anchors_mm: [["), std::string::npos);
  EXPECT_EQ(text->find("nan"), std::string::npos);
}

TEST(CalibrationFile, NoSigmaNoFile) {
  GeometryCalibration c;
  c.message = "steps_only calibration not usable: rank deficient";
  auto text = format_calibration_yaml(c);
  ASSERT_FALSE(text.has_value());
  EXPECT_NE(text.error().message.find("no 1-sigma"), std::string::npos);
}

TEST(CalibrationFile, AtomicWriteReplacesOrLeavesTheOldFile) {
  const cdpr::test::TempDir dir("cdpr_calib_file_");
  const std::string p = (dir.path() / "out.yaml").string();
  ASSERT_TRUE(write_file_atomically(p, "first\n").has_value());
  ASSERT_TRUE(write_file_atomically(p, "second\n").has_value());
  EXPECT_EQ(slurp(p), "second\n");
  // A folder that does not exist: an error, and nothing else is touched.
  auto bad = write_file_atomically((dir.path() / "missing" / "out.yaml").string(), "x");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("cannot create a temporary file"), std::string::npos);
  EXPECT_EQ(slurp(p), "second\n");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1);  // no temporary left behind
}

}  // namespace
}  // namespace cdpr::calib
