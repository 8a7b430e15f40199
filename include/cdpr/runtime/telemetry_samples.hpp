// The plain values the daemon's threads hand to the telemetry (lcm) thread through SPSC
// queues. Fixed-size (no heap) for what flows at frame or control rate; acknowledgements and
// calibrations are rare and carry strings.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/control/controller.hpp"

namespace cdpr::runtime {

template <std::size_t N>
void copy_text(std::array<char, N>& out, std::string_view text) {
  const std::size_t n = std::min(text.size(), N - 1);
  std::copy_n(text.data(), n, out.data());
  out[n] = '\0';
}

/// Control thread -> lcm thread, at the state rate.
struct StateSample {
  std::int64_t utime = 0;
  std::int64_t sequence = 0;
  control::Mode mode = control::Mode::idle;
  std::array<char, 160> fault{};
  std::int64_t active_id = 0;
  bool homed = false;
  std::uint64_t calibration_generation = 0;
  Eigen::Vector2d commanded_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d planned_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_mm = Eigen::Vector2d::Zero();
  bool measured_valid = false;
  Eigen::Vector2d measured_sigma_mm = Eigen::Vector2d::Zero();
  double measurement_age_s = 0;
  Eigen::Vector2d correction_mm = Eigen::Vector2d::Zero();
  std::array<double, kCables> cable_length_mm{};
  std::array<std::int64_t, kCables> target_steps{};
  std::array<std::int64_t, kCables> reported_steps{};
  bool reported_valid = false;
  Eigen::Vector2d board_mm = Eigen::Vector2d::Zero();  ///< forward kinematics of reported_steps
  bool board_valid = false;
  double loop_time_s = 0;
  /// The newest measurement a control tick has used, and when that tick first read it
  /// (CLOCK_MONOTONIC ns): the latency breakdown's control stage.
  std::uint64_t frame_generation = 0;
  std::int64_t frame_used_ns = 0;
};

/// Vision thread -> lcm thread, once per processed frame.
struct LandmarksSample {
  static constexpr int kMaxLandmarks = 8;
  struct Landmark {
    std::array<char, 32> name{};
    double size_mm = 0;
    std::array<double, 2> center_px{};
    std::array<std::array<double, 2>, 4> corners_px{};
  };
  std::int64_t utime = 0;
  std::int64_t frame_utime = 0;
  std::int64_t frame_sequence = 0;
  std::array<char, 24> mode{};
  double vision_time_s = 0;
  int count = 0;
  std::array<Landmark, kMaxLandmarks> landmarks{};
  bool effector_valid = false;
  Eigen::Vector2d effector_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d effector_sigma_mm = Eigen::Vector2d::Zero();
  std::array<double, 2> effector_center_px{};
};

/// Control thread (or the lcm thread for malformed commands) -> CDPR_COMMAND_ACK.
struct AckSample {
  std::int64_t id = 0;
  std::string name;
  bool accepted = false;
  bool done = false;
  bool succeeded = false;
  std::string reason;
  std::vector<double> error_mm;
};

/// Control thread -> CDPR_CALIBRATION, when the geometry in use changes or a calibration ends.
struct CalibrationSample {
  std::string source;  ///< nominal | file:<path> | calibrated | self-calibration
  bool applied = true;
  std::string reason;
  RobotConfig robot;
  DrivesConfig drives;
  std::array<double, kCables> length_at_zero_steps_mm{};
  std::optional<calib::GeometrySigma> sigma;
  double residual_rms_mm = 0;
  int samples_used = 0;
  int samples_rejected = 0;
  /// A calibration in the loop that just ended: where its time went (logged by the daemon).
  std::optional<control::CalibrationTiming> timing;
};

}  // namespace cdpr::runtime
