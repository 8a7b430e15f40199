// The daemon's drift stage: observations only at rest with fresh frames, off before a
// calibration, and a jump seen when the camera is bumped.
#include <gtest/gtest.h>

#include <cdpr/drift_t.hpp>

#include "cdpr/config/config.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/runtime/drift_stage.hpp"

namespace cdpr::runtime {
namespace {

struct Stream {
  RobotModel model = *RobotModel::create(load_config(CDPR_SOURCE_DIR "/config/default.yaml").robot,
                                         load_config(CDPR_SOURCE_DIR "/config/default.yaml").drives);
  double t = 0;
  std::uint64_t frame = 0;

  /// States at 200 Hz for `seconds` at `pose`, frames at 15 Hz, the camera off by `bump`.
  void run(DriftStage& stage, const Eigen::Vector2d& pose, double seconds, control::Mode mode,
           const Eigen::Vector2d& bump = {0, 0}, const RobotModel* truth = nullptr) {
    StateSample s;
    s.mode = mode;
    const MotorSteps steps = model.steps_for_pose(pose);
    for (int i = 0; i < kCables; ++i) {
      s.reported_steps[static_cast<std::size_t>(i)] = steps[static_cast<std::size_t>(i)];
      s.target_steps[static_cast<std::size_t>(i)] = steps[static_cast<std::size_t>(i)];
    }
    s.reported_valid = true;
    s.measured_valid = true;
    s.measured_sigma_mm = {0.02, 0.02};
    for (double end = t + seconds; t < end; t += 0.005) {
      frame = static_cast<std::uint64_t>(t * 15.0);
      s.frame_generation = frame;
      s.measured_mm = (truth ? truth->forward(truth->lengths_for_steps(steps), pose).pose_mm : pose) + bump;
      stage.on_state(s, t);
    }
  }
};

TEST(DriftStage, IsOffUntilACalibrationAndThenWatchesOnlyAtRest) {
  Stream st;
  DriftStage stage;
  st.run(stage, {470, 450}, 5, control::Mode::holding);
  EXPECT_EQ(stage.status(), "off: not calibrated");
  EXPECT_EQ(stage.observations(), 0);
  stage.on_calibration(st.model, "calibration.yaml");
  st.run(stage, {470, 450}, 5, control::Mode::moving);
  EXPECT_EQ(stage.observations(), 0) << "nothing while a command moves the robot";
  st.run(stage, {470, 450}, 10.0, control::Mode::holding);
  // Settles 0.5 s, then at most one observation per 0.5 s.
  EXPECT_GE(stage.observations(), 17);
  EXPECT_LE(stage.observations(), 20);
  EXPECT_EQ(stage.status().substr(0, 4), "fine") << stage.status();
}

TEST(DriftStage, ABumpedCameraIsAJump) {
  Stream st;
  DriftStage stage;
  stage.on_calibration(st.model, "calibration.yaml");
  const Eigen::Vector2d poses[] = {{400, 380}, {560, 420}, {470, 560}, {380, 500}, {520, 330}};
  for (int k = 0; k < 60; ++k) st.run(stage, poses[k % 5], 3.0, control::Mode::holding);
  ASSERT_TRUE(stage.report().has_value());
  EXPECT_EQ(stage.report()->verdict, calib::DriftVerdict::fine) << stage.status();
  for (int k = 0; k < 20; ++k) st.run(stage, poses[k % 5], 3.0, control::Mode::holding, {1.5, 0.5});
  EXPECT_EQ(stage.report()->verdict, calib::DriftVerdict::jump) << stage.status();
  EXPECT_NE(stage.status().find("camera_mm"), std::string::npos) << stage.status();
}

// A drum slips 0.5 mm: the jump names it, and the status carries the self-calibration that
// would correct it (not applied by the daemon).
TEST(DriftStage, ARobotChangeComesWithItsSelfCalibration) {
  Stream st;
  DriftStage stage;
  stage.on_calibration(st.model, "calibration.yaml");
  const Eigen::Vector2d poses[] = {{400, 380}, {560, 420}, {470, 560}, {380, 500}, {520, 330}, {600, 600}};
  for (int k = 0; k < 72; ++k) st.run(stage, poses[k % 6], 3.0, control::Mode::holding);
  EXPECT_FALSE(stage.self_calibration().has_value()) << stage.status();
  RobotConfig robot = st.model.robot();
  DrivesConfig drives = st.model.drives();
  std::array<double, kCables> l0{};
  for (int i = 0; i < kCables; ++i) l0[static_cast<std::size_t>(i)] = st.model.length_at_zero_steps_mm()[i];
  l0[2] += 0.5;
  drives.length_at_zero_steps_mm = l0;
  const RobotModel slipped = *RobotModel::create(robot, drives);
  for (int k = 0; k < 36; ++k) st.run(stage, poses[k % 6], 3.0, control::Mode::holding, {0, 0}, &slipped);
  EXPECT_EQ(stage.report()->verdict, calib::DriftVerdict::jump) << stage.status();
  ASSERT_TRUE(stage.self_calibration().has_value()) << stage.status();
  EXPECT_TRUE(stage.self_calibration()->usable) << stage.status();
  EXPECT_NE(stage.status().find("self-calibration: length_at_zero_steps_mm[2] +0.5"), std::string::npos) << stage.status();
  // CDPR_DRIFT carries the same, field by field, and survives the wire.
  cdpr::drift_t m;
  fill_drift_message(stage, 123, m);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  auto back = io::decode_message<cdpr::drift_t>(bytes);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->verdict, "jump");
  EXPECT_EQ(back->message, stage.status());
  ASSERT_GE(back->num_named, 1);
  EXPECT_EQ(back->named_parameter.size(), static_cast<std::size_t>(back->num_named));
  EXPECT_TRUE(back->self_calibration_usable);
  EXPECT_NE(back->self_calibration.find("length_at_zero_steps_mm[2]"), std::string::npos) << back->self_calibration;
  bytes[8 + 8 + 8 + 4 + back->verdict.size() + 1 + 4 + back->message.size() + 1 + 24] = 0x7f;  // num_named huge
  EXPECT_FALSE(io::decode_message<cdpr::drift_t>(bytes).has_value());
  const std::uint64_t before = stage.generation();
  stage.on_calibration(*stage.self_calibration()->model, "self-calibration");
  EXPECT_FALSE(stage.self_calibration().has_value());
  EXPECT_GT(stage.generation(), before);
  fill_drift_message(stage, 124, m);
  EXPECT_EQ(m.verdict, "fine");
  EXPECT_EQ(m.num_named, 0);
}

}  // namespace
}  // namespace cdpr::runtime
