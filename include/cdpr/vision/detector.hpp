// The landmark detector: finds the red squares of a frame, locates their edges to a fraction
// of a pixel and measures the effector in world millimetres (issue 3).
//
// Pipeline: excess red (R - Y of BT.601; on YCbCr frames the Cr plane, R - Y = 1.402 (Cr - 128))
// thresholded on a decimated grid to find blobs; square blobs classified as fixed landmarks and
// effector from the configured layout; then on full-resolution data each side's edge is located
// on the unclipped signal, one robust line fitted per side, corners = line intersections, centre
// = diagonals' intersection; in the fronto-parallel modes (similarity, pose with fewer than four
// fixed landmarks) the four lines are then refitted as one square (one angle, one side); finally the configured measurement (scale | similarity |
// homography | pose | auto). With tracking on, later frames search windows around the last
// positions and fall back to the full frame when a landmark is lost; the fixed landmarks' last
// full fit is kept and only checked per frame (refitted when the check sees it move by more than
// vision.fixed_moved_px, or after vision.fixed_refit_frames frames).
//
// Threading: one detector per thread (it owns its buffers and tracking state). After the first
// frames of a given size, detect() and detect_bgr() do not allocate (mode `scale` excepted: it
// is the starting method done the plain OpenCV way).
#pragma once

#include <memory>
#include <optional>
#include <span>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/vision/camera_intrinsics.hpp"
#include "cdpr/vision/detection.hpp"
#include "cdpr/vision/vision_options.hpp"

namespace cdpr::vision {

class LandmarkDetector {
 public:
  /// Fails on an inconsistent config (e.g. mode pose without intrinsics, homography with fewer
  /// than four fixed landmarks).
  static Result<LandmarkDetector> create(const VisionConfig& cfg,
                                         std::optional<CameraIntrinsics> intrinsics = std::nullopt);
  LandmarkDetector(LandmarkDetector&&) noexcept;
  LandmarkDetector& operator=(LandmarkDetector&&) noexcept;
  ~LandmarkDetector();

  /// Full-range BT.601 YCbCr planes (4:2:0, 4:2:2 or 4:4:4). The result stays valid until the
  /// next call. A bad frame gives ok = false with a one-line error.
  const DetectionResult& detect(const YCbCrView& frame);
  /// Interleaved BGR (files, tests).
  const DetectionResult& detect_bgr(const BgrView& frame);

  /// Tracking: the image rectangles the next detect_windows() reads, one per landmark (its
  /// predicted box plus vision.tracking_margin_px and the edge profiles' reach, clipped to the
  /// last frame), written to `out`. Returns their count; 0 when the next frame is searched whole
  /// (tracking off or lost, no frame yet, mode scale) or `out` has too little room.
  int tracking_windows(std::span<PixelRect> out) const;
  /// detect() for a frame whose pixels are valid only inside tracking_windows() (a partial
  /// decode): when tracking cannot measure it from them, nothing else is read and the result is
  /// ok = false with full_frame_needed set; tracking is reset, so the caller decodes the whole
  /// frame and calls detect() on it, with the same result detect() alone would have given.
  const DetectionResult& detect_windows(const YCbCrView& frame);

  /// Forget the tracking state: the next frame is searched whole.
  void reset_tracking();
  /// Tracking mode: how many times a fixed landmark was refitted in full (its per-frame check
  /// saw it move, or its fit was vision.fixed_refit_frames old). For health reports and tests.
  long fixed_refits() const;
  /// The measurement `auto` resolved to (or the configured one).
  std::string_view mode() const;

 private:
  struct Impl;
  explicit LandmarkDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdpr::vision
