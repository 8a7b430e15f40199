// The daemon's drift monitoring (lcm thread): picks from the state stream the moments the robot
// is at rest with a fresh camera measurement, feeds them to the drift monitor (calib/), and keeps
// its verdict as one line for the health message. Before any calibration there is nothing to
// drift from: the monitor is off and says so.
#pragma once

#include <optional>
#include <string>

#include "cdpr/calib/drift_monitor.hpp"
#include "cdpr/calib/drift_self_calibration.hpp"
#include "cdpr/runtime/telemetry_samples.hpp"

namespace cdpr {
struct drift_t;
}  // namespace cdpr

namespace cdpr::runtime {

/// When an observation is taken.
struct DriftStageOptions {
  double settle_s = 0.5;         ///< the board's steps unchanged and on target this long
  double min_period_s = 0.5;     ///< at most one observation per this period
  double max_measurement_age_s = 0.2;
};

class DriftStage {
 public:
  explicit DriftStage(const DriftStageOptions& options = {}, const calib::DriftMonitorOptions& monitor = {});

  /// A calibration was applied or loaded (`model` is its geometry): the monitor starts over.
  /// `source` names it for the status line.
  void on_calibration(const RobotModel& model, const std::string& source);
  /// Every state sample, in order. `t_s`: its time (monotonic seconds).
  void on_state(const StateSample& s, double t_s);

  /// "off: not calibrated", or the monitor's message ("fine", "jump: ..."); after a change,
  /// also the self-calibration it supports ("; self-calibration: ... (not applied)") or why none.
  const std::string& status() const { return status_; }
  /// The monitor's report (nullopt while off).
  std::optional<calib::DriftReport> report() const;
  int observations() const { return observations_; }
  /// Increases with every observation and every start-over: when CDPR_DRIFT is due.
  std::uint64_t generation() const { return generation_; }
  /// The self-calibration the latest report supports (nullopt while off or fine).
  const std::optional<calib::SelfCalibration>& self_calibration() const { return self_calibration_; }

 private:
  bool at_rest(const StateSample& s, double t_s);

  DriftStageOptions options_;
  calib::DriftMonitorOptions monitor_options_;
  std::optional<calib::DriftMonitor> monitor_;
  std::optional<calib::SelfCalibration> self_calibration_;
  std::string status_ = "off: not calibrated";
  std::array<std::int64_t, kCables> last_steps_{};
  double steady_since_s_ = -1;
  double last_observation_s_ = -1e18;
  std::uint64_t last_frame_generation_ = 0;
  int observations_ = 0;
  std::uint64_t generation_ = 0;
};

/// The CDPR_DRIFT message for the stage's latest report (instance_id left to the caller).
void fill_drift_message(const DriftStage& stage, std::int64_t utime, drift_t& out);

}  // namespace cdpr::runtime
