// The daemon's LCM channel names (DESIGN.md "Interfaces the tools agree on"), in one place for
// the daemon, the command client and the tools. Types in lcm/*.lcm, package cdpr.
#pragma once

namespace cdpr::io {

inline constexpr const char* kCommandChannel = "CDPR_COMMAND";
inline constexpr const char* kCommandAckChannel = "CDPR_COMMAND_ACK";
inline constexpr const char* kStateChannel = "CDPR_STATE";
inline constexpr const char* kLandmarksChannel = "CDPR_LANDMARKS";
inline constexpr const char* kHealthChannel = "CDPR_HEALTH";
inline constexpr const char* kCalibrationChannel = "CDPR_CALIBRATION";
/// The drift monitor's verdict field by field (lcm/drift_t.lcm), with every observation.
inline constexpr const char* kDriftChannel = "CDPR_DRIFT";
/// Simulator only: the robot's true pose (lcm/sim_truth_t.lcm), never published on a real robot.
inline constexpr const char* kSimTruthChannel = "CDPR_SIM_TRUTH";
/// The latest frame, downscaled, as a JPEG (image_t) at lcm.image_rate_hz, for `cdpr view`.
inline constexpr const char* kImageChannel = "CDPR_IMAGE";

}  // namespace cdpr::io
