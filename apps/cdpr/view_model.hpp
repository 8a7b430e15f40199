// What `cdpr view` knows about the running daemon: the latest of its LCM messages (state,
// health, landmarks, calibration, image, the commands sent to it), kept as they arrive and
// turned into the JSON the page draws. The image is paired with the detection of the same frame
// (frame_sequence), so the overlay is drawn over the picture it was measured on. The path error
// of a frame is the distance from its measured position to the planned path (the polyline of
// the planned poses of the last seconds): the robot runs up to control.stream_lead_s behind the
// plan, so "measured minus the plan at the frame's time" would mostly show that lag.
// Threads: the on_* calls come from the LCM thread, the readers from the HTTP server's threads;
// one mutex guards everything (nothing here is real-time).
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <cdpr/calibration_t.hpp>
#include <cdpr/command_t.hpp>
#include <cdpr/health_t.hpp>
#include <cdpr/image_t.hpp>
#include <cdpr/landmarks_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/vision/vision_options.hpp"

namespace cdpr::cli {

/// One point of the page's plots: a frame's path error and the correction then, mm.
struct ViewSample {
  double t_s = 0;            ///< the frame's capture time, daemon clock
  double path_error_mm = 0;  ///< distance from the measured position to the planned path
  double correction_x_mm = 0, correction_y_mm = 0;
};

class ViewModel {
 public:
  /// `fixed`: the configured fixed landmarks (their world centres place the planned pose and
  /// path in the image). `now_s`: the view's clock (seconds), for the ages it reports.
  ViewModel(std::vector<FixedLandmarkConfig> fixed, bool allow_commands);

  void on_state(const cdpr::state_t& m, double now_s);
  void on_health(const cdpr::health_t& m, double now_s);
  void on_landmarks(const cdpr::landmarks_t& m);
  void on_calibration(const cdpr::calibration_t& m);
  void on_image(cdpr::image_t m);
  void on_command(const cdpr::command_t& m);
  void count_malformed();

  /// Everything the page shows, as of `now_s`; `plot_since` is the number of plot samples the
  /// caller already has (the ones after it are included, and "plot_end" says the new count).
  nlohmann::json snapshot(double now_s, std::uint64_t plot_since) const;
  /// The JPEG of frame `sequence` if it is among the last few images, else nullopt.
  std::optional<std::vector<std::uint8_t>> jpeg(std::int64_t sequence) const;

  /// Distance from `p` to the polyline through the planned poses of `states` (to the one pose
  /// when there is one; nullopt when there is none).
  static std::optional<double> distance_to_plan(const std::deque<cdpr::state_t>& states, const cdpr::pose2_t& p);
  /// The similarity (px = a w + t, complex numbers: scale and rotation a, shift t) from world mm
  /// to image px through the fixed landmarks of `m` matched by name; nullopt with fewer than two.
  static std::optional<nlohmann::json> world_to_image(const cdpr::landmarks_t& m,
                                                      const std::vector<FixedLandmarkConfig>& fixed);

 private:
  nlohmann::json image_json() const;
  nlohmann::json state_json(double now_s) const;
  void add_sample(const cdpr::landmarks_t& m);

  mutable std::mutex m_;
  std::vector<FixedLandmarkConfig> fixed_;
  bool allow_commands_;
  std::optional<cdpr::state_t> state_;
  double state_at_s_ = 0;
  std::optional<cdpr::health_t> health_;
  double health_at_s_ = 0;
  std::optional<cdpr::calibration_t> calibration_;
  std::deque<cdpr::state_t> states_;                ///< the last seconds, for the plan at a frame's time
  std::map<std::int64_t, cdpr::landmarks_t> detections_;  ///< the last frames' by sequence
  std::deque<cdpr::image_t> images_;                ///< the last few
  std::map<std::int64_t, cdpr::command_t> commands_;  ///< by id, the last few
  std::deque<std::pair<double, double>> trail_px_;  ///< measured effector centres, image px
  std::deque<cdpr::pose2_t> planned_trail_mm_;      ///< planned poses, one per frame
  std::deque<ViewSample> samples_;
  std::uint64_t samples_end_ = 0;                   ///< samples ever added (index after the last)
  std::uint64_t states_heard_ = 0, images_heard_ = 0, detections_heard_ = 0, malformed_ = 0;
};

}  // namespace cdpr::cli
