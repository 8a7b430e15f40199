#include "view_model.hpp"

#include <algorithm>
#include <cmath>
#include <complex>

namespace cdpr::cli {

namespace {

constexpr double kStateHistory_s = 3.0;    // covers a frame's age when its detection arrives
constexpr std::size_t kDetections = 64;    // frames whose detection an image can be paired with
constexpr std::size_t kImages = 4;
constexpr std::size_t kCommands = 16;
constexpr std::size_t kTrail = 900;        // 60 s at 15 frames per second
constexpr std::size_t kSamples = 2000;

nlohmann::json xy(double x, double y) { return nlohmann::json::array({x, y}); }
nlohmann::json xy(const cdpr::pose2_t& p) { return xy(p.x_mm, p.y_mm); }
double us_to_s(std::int64_t us) { return static_cast<double>(us) * 1e-6; }

// The planned pose at daemon time `utime` from the state history (linear between the two
// states around it; the nearest end outside it).
std::optional<cdpr::pose2_t> planned_at(const std::deque<cdpr::state_t>& states, std::int64_t utime) {
  if (states.empty()) return std::nullopt;
  if (utime <= states.front().utime) return states.front().planned;
  for (std::size_t i = 1; i < states.size(); ++i) {
    const cdpr::state_t& b = states[i];
    if (b.utime < utime) continue;
    const cdpr::state_t& a = states[i - 1];
    const double f = b.utime == a.utime ? 1.0 : static_cast<double>(utime - a.utime) / static_cast<double>(b.utime - a.utime);
    return cdpr::pose2_t{a.planned.x_mm + f * (b.planned.x_mm - a.planned.x_mm),
                         a.planned.y_mm + f * (b.planned.y_mm - a.planned.y_mm)};
  }
  return states.back().planned;
}

nlohmann::json landmarks_json(const cdpr::landmarks_t& m) {
  nlohmann::json marks = nlohmann::json::array();
  for (const cdpr::landmark_t& l : m.landmarks) {
    nlohmann::json corners = nlohmann::json::array();
    for (const auto& c : l.corners_px) corners.push_back(xy(c[0], c[1]));
    marks.push_back({{"name", l.name}, {"size_mm", l.size_mm}, {"center_px", xy(l.center_px[0], l.center_px[1])},
                     {"corners_px", corners}});
  }
  return {{"frame_sequence", m.frame_sequence},
          {"frame_utime", m.frame_utime},
          {"mode", m.mode},
          {"vision_time_s", m.vision_time_s},
          {"landmarks", marks},
          {"effector_valid", m.effector_valid != 0},
          {"effector_mm", xy(m.effector)},
          {"effector_sigma_mm", xy(m.effector_sigma_mm[0], m.effector_sigma_mm[1])},
          {"effector_center_px", xy(m.effector_center_px[0], m.effector_center_px[1])}};
}

nlohmann::json health_json(const cdpr::health_t& h, double age_s) {
  nlohmann::json threads = nlohmann::json::array();
  for (const auto& t : h.threads) {
    threads.push_back({{"name", t.name}, {"loop_mean_s", t.loop_mean_s}, {"loop_max_s", t.loop_max_s},
                       {"period_s", t.period_s}, {"overruns", t.overruns},
                       {"overruns_total", t.overruns_total}});
  }
  return {{"age_s", age_s},
          {"frame_rate_hz", h.frame_rate_hz},
          {"processed_rate_hz", h.processed_rate_hz},
          {"frames_captured", h.frames_captured},
          {"frames_dropped", h.frames_dropped},
          {"frames_corrupt", h.frames_corrupt},
          {"frames_lost", h.frames_lost},
          {"latency_mean_s", h.latency_mean_s},
          {"latency_max_s", h.latency_max_s},
          {"camera_status", h.camera_status},
          {"link_status", h.link_status},
          {"camera_reopens", h.camera_reopens},
          {"link_reconnects", h.link_reconnects},
          {"threads", threads}};
}

nlohmann::json calibration_json(const cdpr::calibration_t& c) {
  nlohmann::json anchors = nlohmann::json::array();
  for (std::size_t i = 0; i < c.anchors.size(); ++i) {
    anchors.push_back({{"anchor_mm", xy(c.anchors[i])},
                       {"anchor_sigma_mm", xy(c.anchor_sigma_mm[i][0], c.anchor_sigma_mm[i][1])},
                       {"diameter_mm", c.effective_diameter_mm[i]},
                       {"length_at_zero_steps_mm", c.length_at_zero_steps_mm[i]}});
  }
  return {{"source", c.source},         {"applied", c.applied != 0},
          {"reason", c.reason},         {"residual_rms_mm", c.residual_rms_mm},
          {"samples_used", c.samples_used}, {"samples_rejected", c.samples_rejected},
          {"cables", anchors}};
}

template <class T>
void keep_last(std::deque<T>& d, std::size_t n) {
  while (d.size() > n) d.pop_front();
}

}  // namespace

ViewModel::ViewModel(std::vector<FixedLandmarkConfig> fixed, bool allow_commands)
    : fixed_(std::move(fixed)), allow_commands_(allow_commands) {}

void ViewModel::on_state(const cdpr::state_t& m, double now_s) {
  const std::lock_guard<std::mutex> lock(m_);
  // A restart (new instance) starts the history afresh: its clock and plan are another run's.
  if (state_ && state_->instance_id != m.instance_id) states_.clear();
  state_ = m;
  state_at_s_ = now_s;
  ++states_heard_;
  states_.push_back(m);
  while (!states_.empty() && us_to_s(m.utime - states_.front().utime) > kStateHistory_s) states_.pop_front();
}

void ViewModel::on_health(const cdpr::health_t& m, double now_s) {
  const std::lock_guard<std::mutex> lock(m_);
  health_ = m;
  health_at_s_ = now_s;
}

void ViewModel::on_landmarks(const cdpr::landmarks_t& m) {
  const std::lock_guard<std::mutex> lock(m_);
  ++detections_heard_;
  detections_[m.frame_sequence] = m;
  while (detections_.size() > kDetections) detections_.erase(detections_.begin());
  if (m.effector_valid) {
    trail_px_.emplace_back(m.effector_center_px[0], m.effector_center_px[1]);
    keep_last(trail_px_, kTrail);
  }
  add_sample(m);
}

// Called with the lock held.
void ViewModel::add_sample(const cdpr::landmarks_t& m) {
  const std::optional<cdpr::pose2_t> plan = planned_at(states_, m.frame_utime);
  if (!plan) return;
  planned_trail_mm_.push_back(*plan);
  keep_last(planned_trail_mm_, kTrail);
  if (!m.effector_valid || !state_) return;
  ViewSample s;
  s.t_s = us_to_s(m.frame_utime);
  s.path_error_mm = distance_to_plan(states_, m.effector).value_or(0.0);
  s.correction_x_mm = state_->correction.x_mm;
  s.correction_y_mm = state_->correction.y_mm;
  samples_.push_back(s);
  ++samples_end_;
  keep_last(samples_, kSamples);
}

void ViewModel::on_calibration(const cdpr::calibration_t& m) {
  const std::lock_guard<std::mutex> lock(m_);
  calibration_ = m;
}

void ViewModel::on_image(cdpr::image_t m) {
  const std::lock_guard<std::mutex> lock(m_);
  ++images_heard_;
  images_.push_back(std::move(m));
  keep_last(images_, kImages);
}

void ViewModel::on_command(const cdpr::command_t& m) {
  const std::lock_guard<std::mutex> lock(m_);
  commands_[m.id] = m;
  while (commands_.size() > kCommands) commands_.erase(commands_.begin());
}

void ViewModel::count_malformed() {
  const std::lock_guard<std::mutex> lock(m_);
  ++malformed_;
}

std::optional<double> ViewModel::distance_to_plan(const std::deque<cdpr::state_t>& states, const cdpr::pose2_t& p) {
  if (states.empty()) return std::nullopt;
  double best = std::hypot(p.x_mm - states.front().planned.x_mm, p.y_mm - states.front().planned.y_mm);
  for (std::size_t i = 1; i < states.size(); ++i) {
    const cdpr::pose2_t& a = states[i - 1].planned;
    const cdpr::pose2_t& b = states[i].planned;
    const double dx = b.x_mm - a.x_mm, dy = b.y_mm - a.y_mm, len2 = dx * dx + dy * dy;
    const double u = len2 > 0 ? std::clamp(((p.x_mm - a.x_mm) * dx + (p.y_mm - a.y_mm) * dy) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, std::hypot(p.x_mm - (a.x_mm + u * dx), p.y_mm - (a.y_mm + u * dy)));
  }
  return best;
}

std::optional<nlohmann::json> ViewModel::world_to_image(const cdpr::landmarks_t& m,
                                                        const std::vector<FixedLandmarkConfig>& fixed) {
  using C = std::complex<double>;
  std::vector<std::pair<C, C>> pairs;  // world mm, image px
  for (const cdpr::landmark_t& l : m.landmarks) {
    for (const FixedLandmarkConfig& f : fixed) {
      if (f.name == l.name) pairs.emplace_back(C(f.center_mm.x(), f.center_mm.y()), C(l.center_px[0], l.center_px[1]));
    }
  }
  if (pairs.size() < 2) return std::nullopt;
  C wm(0, 0), zm(0, 0);
  for (const auto& [w, z] : pairs) {
    wm += w;
    zm += z;
  }
  wm /= static_cast<double>(pairs.size());
  zm /= static_cast<double>(pairs.size());
  C num(0, 0);
  double den = 0;
  for (const auto& [w, z] : pairs) {
    num += (z - zm) * std::conj(w - wm);
    den += std::norm(w - wm);
  }
  if (!(den > 0)) return std::nullopt;
  const C a = num / den;  // least squares: z = a w + t
  const C t = zm - a * wm;
  return nlohmann::json{{"a", xy(a.real(), a.imag())}, {"t", xy(t.real(), t.imag())}};
}

// Called with the lock held. The newest image with the detection of its own frame (null when
// that detection has not been heard).
nlohmann::json ViewModel::image_json() const {
  if (images_.empty()) return nullptr;
  const cdpr::image_t& im = images_.back();
  nlohmann::json j = {{"frame_sequence", im.frame_sequence},
                      {"frame_utime", im.frame_utime},
                      {"width_px", im.width_px},
                      {"height_px", im.height_px},
                      {"step", im.step},
                      {"frame_width_px", im.frame_width_px},
                      {"frame_height_px", im.frame_height_px},
                      {"bytes", im.size},
                      {"planned_mm", nullptr},
                      {"detection", nullptr},
                      {"world_to_image", nullptr}};
  if (auto p = planned_at(states_, im.frame_utime)) j["planned_mm"] = xy(*p);
  if (auto d = detections_.find(im.frame_sequence); d != detections_.end()) {
    j["detection"] = landmarks_json(d->second);
    if (auto map = world_to_image(d->second, fixed_)) j["world_to_image"] = *map;
  }
  return j;
}

// Called with the lock held.
nlohmann::json ViewModel::state_json(double now_s) const {
  if (!state_) return nullptr;
  const cdpr::state_t& s = *state_;
  nlohmann::json command = nullptr;
  if (auto c = commands_.find(s.active_command_id); c != commands_.end()) {
    command = {{"id", c->second.id}, {"name", c->second.name}, {"args", c->second.args}, {"text", c->second.text}};
  }
  return {{"age_s", now_s - state_at_s_},
          {"utime", s.utime},
          {"instance_id", s.instance_id},
          {"sequence", s.sequence},
          {"mode", s.mode},
          {"fault", s.fault},
          {"homed", s.homed != 0},
          {"active_command_id", s.active_command_id},
          {"active_command", command},
          {"calibration_generation", s.calibration_generation},
          {"planned_mm", xy(s.planned)},
          {"commanded_mm", xy(s.commanded)},
          {"measured_mm", xy(s.measured)},
          {"measured_valid", s.measured_valid != 0},
          {"measured_sigma_mm", xy(s.measured_sigma_mm[0], s.measured_sigma_mm[1])},
          {"measurement_age_s", s.measurement_age_s},
          {"correction_mm", xy(s.correction)},
          {"cable_length_mm", s.cable_length_mm},
          {"loop_time_s", s.loop_time_s}};
}

nlohmann::json ViewModel::snapshot(double now_s, std::uint64_t plot_since) const {
  const std::lock_guard<std::mutex> lock(m_);
  nlohmann::json trail = nlohmann::json::array(), planned = nlohmann::json::array(), plot = nlohmann::json::array();
  for (const auto& [x, y] : trail_px_) trail.push_back(xy(x, y));
  for (const cdpr::pose2_t& p : planned_trail_mm_) planned.push_back(xy(p));
  const std::uint64_t first = samples_end_ - samples_.size();
  for (std::uint64_t i = std::max(plot_since, first); i < samples_end_; ++i) {
    const ViewSample& v = samples_[static_cast<std::size_t>(i - first)];
    plot.push_back({v.t_s, v.path_error_mm, v.correction_x_mm, v.correction_y_mm});
  }
  nlohmann::json latest = nullptr;
  if (!detections_.empty()) latest = landmarks_json(detections_.rbegin()->second);
  return {{"allow_commands", allow_commands_},
          {"heard", {{"states", states_heard_}, {"detections", detections_heard_}, {"images", images_heard_},
                     {"malformed", malformed_}}},
          {"state", state_json(now_s)},
          {"health", health_ ? health_json(*health_, now_s - health_at_s_) : nlohmann::json(nullptr)},
          {"calibration", calibration_ ? calibration_json(*calibration_) : nlohmann::json(nullptr)},
          {"image", image_json()},
          {"latest_detection", latest},
          {"trail_px", trail},
          {"planned_trail_mm", planned},
          {"plot", plot},
          {"plot_end", samples_end_}};
}

std::optional<std::vector<std::uint8_t>> ViewModel::jpeg(std::int64_t sequence) const {
  const std::lock_guard<std::mutex> lock(m_);
  for (auto it = images_.rbegin(); it != images_.rend(); ++it) {
    if (it->frame_sequence == sequence) return it->jpeg;
  }
  return std::nullopt;
}

}  // namespace cdpr::cli
