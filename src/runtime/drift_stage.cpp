// The daemon's drift monitoring (see the header).
#include "cdpr/runtime/drift_stage.hpp"

#include <cdpr/drift_t.hpp>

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
  ++generation_;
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
  ++generation_;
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

void fill_drift_message(const DriftStage& stage, std::int64_t utime, drift_t& out) {
  out.utime = utime;
  const std::optional<calib::DriftReport> r = stage.report();
  out.verdict = r ? calib::to_string(r->verdict) : "off";
  out.message = stage.status();
  out.observations = r ? r->observations : 0;
  out.skipped_inconsistent = r ? r->skipped_inconsistent : 0;
  out.cusum = r ? r->cusum : 0.0;
  out.model_error_mm = r ? r->model_error_mm : 0.0;
  const std::size_t n = r ? r->named.size() : 0;
  out.num_named = static_cast<std::int32_t>(n);
  out.named_parameter.resize(n);
  out.named_unit.resize(n);
  out.named_change.resize(n);
  out.named_sigma.resize(n);
  out.named_rate_per_h.resize(n);
  out.named_score.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const calib::DriftParameter& d = r->named[i];
    out.named_parameter[i] = d.name;
    out.named_unit[i] = d.unit;
    out.named_change[i] = {d.change.x(), d.change.y()};
    out.named_sigma[i] = {d.sigma.x(), d.sigma.y()};
    out.named_rate_per_h[i] = {d.rate_per_h.x(), d.rate_per_h.y()};
    out.named_score[i] = d.score;
  }
  const auto& sc = stage.self_calibration();
  out.self_calibration_usable = sc && sc->usable;
  out.self_calibration = sc ? sc->message : "";
}

}  // namespace cdpr::runtime
