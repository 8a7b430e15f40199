// `cdpr kinematics` from the shell: JSON out, one-line errors and exit status 2 on bad input.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

const std::string kConfig = std::string(" --config ") + CDPR_SOURCE_DIR + "/config/default.yaml ";

TEST(KinematicsCli, InverseAtHomePrintsEqualLengthsAndZeroSteps) {
  const RunResult r = run(cdpr_exe() + " kinematics" + kConfig + "ik 470 450");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(j["lengths_mm"][i].get<double>(), 650.6919393998976, 1e-9);
    EXPECT_EQ(j["steps"][i].get<long>(), 0);
  }
  EXPECT_TRUE(j["workspace"]["ok"].get<bool>());
  EXPECT_TRUE(j["tensions"]["feasible"].get<bool>());
}

TEST(KinematicsCli, ForwardReportsResidualOfInconsistentLengths) {
  RunResult r = run(cdpr_exe() + " kinematics" + kConfig + "fk 650.6919393998976 650.6919393998976 650.6919393998976 650.6919393998976");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["pose_mm"][0].get<double>(), 470.0, 1e-9);
  EXPECT_TRUE(j["consistent"].get<bool>());
  r = run(cdpr_exe() + " kinematics" + kConfig + "fk 655.69 650.69 650.69 650.69");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["consistent"].get<bool>());
  EXPECT_GT(j["residual_max_mm"].get<double>(), 1.0);
}

TEST(KinematicsCli, BadArgumentsExitTwoWithOneLine) {
  for (const std::string& args : {" kinematics" + kConfig + "ik 1", " kinematics" + kConfig + "ik abc 2",
                                 std::string(" kinematics --config /nonexistent.yaml ik 1 2"), std::string(" nosuchcommand")}) {
    const RunResult r = run(cdpr_exe() + args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_TRUE(r.out.empty()) << args;
    ASSERT_FALSE(r.err.empty()) << args;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  }
}

TEST(KinematicsCli, ConfigErrorIsOneLineNamingFileLineAndKey) {
  const std::string path = testing::TempDir() + "/bad_kin.yaml";
  std::ofstream(path) << "robot:\n  anchors_mm: [[0, 0], [940, 0], [940, 900], [0, 900]]\ndrives:\n  gear_ratio: ten\n";
  const RunResult r = run(cdpr_exe() + " kinematics --config " + path + " ik 470 450");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "cdpr: " + path + ":4: drives.gear_ratio: expected a number, got 'ten'\n");
}

TEST(KinematicsCli, HelpOnEverySubcommand) {
  for (const std::string& sub : {std::string(), std::string(" kinematics"), std::string(" kinematics ik"), std::string(" kinematics fk")}) {
    const RunResult r = run(cdpr_exe() + sub + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub << r.out;
  }
}

}  // namespace
}  // namespace cdpr::test
