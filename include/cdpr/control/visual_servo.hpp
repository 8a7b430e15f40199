// The outer visual loop during paths: corrects the commanded path with the camera's
// measurements, compensating for the measurement's age.
//
// The robot's error with respect to its model is slowly varying (geometry, drum diameters,
// slack), so it is estimated as a bias b = measured - commanded at the frame's capture time,
// and the command becomes planned - b, low-pass filtered by `path_gain` per frame. The pose
// that was commanded when the frame was captured is looked up in a short history (the frame is
// tens of milliseconds old when it arrives; using the current command instead would feed the
// path's own motion back as error). A measurement is ignored when it disagrees both with the
// current correction and with the previous frame by more than outlier_gate_mm (a mis-detection
// jumps for one frame; a real, larger model error is consistent frame to frame and is accepted);
// no measurement for lost_timeout_s is `lost`; the correction is clamped to max_correction_mm
// and `saturated` tells the caller to fault rather than chase a bad model.
//
// Control thread only; fixed-size storage, no allocation.
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "cdpr/control/servo_options.hpp"

namespace cdpr::control {

enum class ServoVerdict { applied, outlier, too_old, no_history };

struct ServoStats {
  std::uint64_t applied = 0;
  std::uint64_t outliers = 0;
  std::uint64_t too_old = 0;
  double last_error_mm = 0;  ///< |planned - measured| at the last applied frame's time
  double last_age_s = 0;     ///< now - capture time of the last frame
};

class VisualServo {
 public:
  static constexpr int kHistory = 512;
  /// While moving, the part of the error along the path is learned with this weight relative to
  /// the part across it: none, since along the path a bias and a timing error look alike (the
  /// along-path part of a bias is learned when the path turns, or at rest).
  static constexpr double kAlongPathWeight = 0.0;
  /// Faster than this (planned, mm/s) the effector counts as moving ...
  static constexpr double kRestSpeed_mm_s = 2.0;
  /// ... over this window before the frame, s, ...
  static constexpr double kDirectionWindow_s = 0.02;
  /// ... or the plan moved at all within this window (the robot still arriving), s.
  static constexpr double kSettleWindow_s = 0.3;
  /// The applied correction follows the estimate with this time constant, s ...
  static constexpr double kCorrectionTimeConstant_s = 0.15;
  /// ... and never faster than this, mm/s.
  static constexpr double kMaxCorrectionRate_mm_s = 10.0;

  explicit VisualServo(const ServoConfig& cfg) : cfg_(cfg) {}

  /// Forgets the history and the correction (a new path, or after a fault).
  void reset(double now_s);
  /// Keeps the correction, forgets the history (hold: the bias stays valid).
  void clear_history();

  /// Records what was planned at time t_s (monotonic seconds, the capture clock) and the pose
  /// actually commanded then (planned + correction at that time). Call once per control tick.
  void record(double t_s, const Eigen::Vector2d& planned_mm, const Eigen::Vector2d& commanded_mm);

  /// Feeds a measurement of the effector taken at capture time `frame_time_s`.
  ServoVerdict on_measurement(double frame_time_s, const Eigen::Vector2d& measured_mm, double now_s);

  /// The pose to command now for a planned pose.
  Eigen::Vector2d command_for(const Eigen::Vector2d& planned_mm) const { return planned_mm + correction_mm_; }
  /// The correction applied now (follows estimate_mm() smoothly, see record()).
  const Eigen::Vector2d& correction_mm() const { return correction_mm_; }
  /// The correction the measurements call for.
  const Eigen::Vector2d& estimate_mm() const { return estimate_mm_; }
  /// Starts from a known correction (e.g. the one homing found at rest).
  void set_correction(const Eigen::Vector2d& c) { correction_mm_ = estimate_mm_ = c; }
  bool saturated() const { return saturated_; }
  /// No usable measurement for longer than lost_timeout_s.
  bool lost(double now_s) const { return now_s - last_good_s_ > cfg_.lost_timeout_s; }
  const ServoStats& stats() const { return stats_; }

 private:
  struct Entry {
    double t_s;
    Eigen::Vector2d planned_mm;
    Eigen::Vector2d commanded_mm;
  };
  bool lookup(double t_s, Entry& out) const;

  ServoConfig cfg_;
  std::array<Entry, kHistory> history_{};
  int head_ = 0;   ///< next slot to write
  int count_ = 0;
  Eigen::Vector2d correction_mm_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d estimate_mm_ = Eigen::Vector2d::Zero();
  double last_record_s_ = 0;
  Eigen::Vector2d previous_ideal_mm_ = Eigen::Vector2d::Zero();
  bool previous_valid_ = false;
  bool saturated_ = false;
  double last_good_s_ = 0;
  ServoStats stats_;
};

}  // namespace cdpr::control
