// The daemon's drift monitoring (see the header).
#include "cdpr/runtime/drift_stage.hpp"

namespace cdpr::runtime {

DriftStage::DriftStage(const DriftStageOptions& options, const calib::DriftMonitorOptions& monitor)
    : options_(options), monitor_options_(monitor) {}

void DriftStage::on_calibration(const RobotModel& model, const std::string& source) {
  auto m = calib::DriftMonitor::create(model, monitor_options_);
  if (!m) {
    monitor_.reset();
    status_ = "off: " + m.error().message;
    return;
  }
  monitor_.emplace(std::move(*m));
  self_calibration_.reset();
  status_ = "fine (watching since " + source + ")";
  steady_since_s_ = -1;
}

std::optional<calib::DriftReport> DriftStage::report() const {
  if (!monitor_) return std::nullopt;
  return monitor_->report();
}

// At rest: not moving by any command, the board on its target steps and unchanged for the settle
// time (the camera then sees the pose those steps give), and a measurement from a new frame.
bool DriftStage::at_rest(const StateSample& s, double t_s) {
  const bool still = s.reported_valid && s.reported_steps == s.target_steps &&
                     (s.mode == control::Mode::holding || s.mode == control::Mode::idle);
  if (!still || s.reported_steps != last_steps_) {
    last_steps_ = s.reported_steps;
    steady_since_s_ = still ? t_s : -1;
    return false;
  }
  if (steady_since_s_ < 0) steady_since_s_ = t_s;
  return t_s - steady_since_s_ >= options_.settle_s && s.measured_valid &&
         s.measurement_age_s <= options_.max_measurement_age_s && s.frame_generation != last_frame_generation_ &&
         t_s - last_observation_s_ >= options_.min_period_s;
}

void DriftStage::on_state(const StateSample& s, double t_s) {
  if (!monitor_ || !at_rest(s, t_s)) return;
  last_frame_generation_ = s.frame_generation;
  last_observation_s_ = t_s;
  calib::DriftObservation obs;
  obs.t_s = t_s;
  for (int i = 0; i < kCables; ++i) obs.steps[static_cast<std::size_t>(i)] = s.reported_steps[static_cast<std::size_t>(i)];
  obs.measured_mm = s.measured_mm;
  obs.sigma_mm = s.measured_sigma_mm;
  const calib::DriftReport& r = monitor_->update(obs);
  status_ = r.message;
  ++observations_;
  if (r.verdict == calib::DriftVerdict::fine) {
    self_calibration_.reset();
    return;
  }
  // What the estimate supports; whether it is applied is the daemon's choice
  // (calibration.self_calibration).
  self_calibration_ = calib::self_calibration(*monitor_);
  status_ += self_calibration_->usable ? "; " + self_calibration_->message
                                       : "; no self-calibration: " + self_calibration_->message;
}

}  // namespace cdpr::runtime
