// Accuracy of the detector on a recorded frame set (data/frames/truth.jsonl, the frame-set
// contract of issue 3): per frame and per category, corner error RMS, effector position error
// for the project's measurement (YCbCr fast path and BGR path) and for mode `scale` (the
// starting method), side by side. Used by the accuracy tests and `cdpr detect --truth`.
// Reads files and allocates: tools and tests only.
#pragma once

#include <string>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::eval {

struct FrameEval {
  std::string image, category, mode;
  bool all_found = false;            ///< every truth landmark detected (YCbCr and BGR paths)
  int false_landmarks = 0;           ///< detections that match no truth landmark (distractors)
  double corner_rms_px = 0;          ///< YCbCr path
  double corner_rms_bgr_px = 0;      ///< BGR path
  double effector_err_mm = 0;        ///< YCbCr path, |position - truth|
  double effector_err_bgr_mm = 0;
  double effector_err_scale_mm = 0;  ///< mode scale; negative if it found no effector
  double sigma_mm = 0;               ///< reported 1-sigma (norm of both axes), YCbCr path
  bool tracked = false;              ///< tracking evaluation: both paths' second call was tracked
  std::string error;                 ///< first detector error, if any
};

struct CategoryStats {
  std::string category, mode;
  int frames = 0;
  int frames_all_found = 0;
  int false_landmarks = 0;
  double corner_rms_px = 0, corner_rms_bgr_px = 0;
  double effector_median_mm = 0, effector_max_mm = 0;
  double effector_bgr_median_mm = 0, effector_bgr_max_mm = 0;
  double scale_median_mm = 0, scale_max_mm = 0;
  int scale_failures = 0;
  int frames_tracked = 0;  ///< tracking evaluation: frames whose second call took the tracked path
};

/// Evaluates every frame of the set. Errors: missing/unreadable truth, images or configs.
/// `tracking`: each frame goes through one tracking detector twice (state reset first) and the
/// second, tracked call is evaluated, so the tracking path is held to the same bounds.
Result<std::vector<CategoryStats>> evaluate_frame_set(const std::string& truth_path,
                                                      std::vector<FrameEval>* frames = nullptr,
                                                      bool tracking = false);

/// The per-category table in Markdown.
std::string markdown_table(const std::vector<CategoryStats>& stats);

}  // namespace cdpr::eval
