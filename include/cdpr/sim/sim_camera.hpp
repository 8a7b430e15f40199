// The simulated webcam, fast enough for a closed loop: renders the robot at its TRUE effector pose
// as a 1920x1080 frame and JPEG-encodes it (4:2:0, like a webcam's MJPEG) in a few milliseconds,
// where render_scene() takes a quarter of a second.
//
// How: everything that does not move (background texture, frame bars, pulleys, fixed landmarks,
// light, vignetting, blur) is rendered once, at create(), by the scene renderer itself. A frame
// is that static layer plus what moves: the four cables from the true anchors to the effector
// (analytic coverage of the image of each cable, blurred like the optics), and the platform and
// effector landmark, re-rendered in a window around the effector exactly as render_scene() does
// (exact area coverage, the same light, blur and vignetting), so scene_truth() holds for the
// effector to ~1e-6 px. Sensor noise changes from frame to frame: a pre-drawn field of normal
// samples, applied at a random offset each frame through a value-dependent sigma (read + shot).
// Not rendered: distractors (their layout depends on the pose in render_scene()), and the
// landmarks' optional surroundings (per-pulley disks, side strips, shadow bands, light ramps,
// paper texture, effector rotation: SceneSpec's defaults are assumed).
//
// Units: world mm (DESIGN.md frame), pixels in OpenCV's convention. No heap allocation per frame
// once warmed (the first frame sizes the buffers; `jpeg`'s capacity is reused). One thread at a
// time (the capture thread); create() is start-up code.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_options.hpp"
#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/scene_raster.hpp"
#include "cdpr/sim/sim_options.hpp"
#include "cdpr/vision/vision_options.hpp"

namespace cdpr::sim {

struct SimCameraOptions {
  int jpeg_quality = 85;  ///< [1, 100]
  /// Seed of the per-frame noise offsets (the noise field itself comes from SceneSpec::seed).
  std::uint64_t seed = 1;
};

class SimCamera {
 public:
  /// The scene for a config: camera, placement and optics of sim.camera.scene (category_spec(scene,
  /// 0)), fixed landmarks from vision.fixed_landmarks, effector size and plane offset from vision,
  /// pulleys at the TRUE anchors (SimRobot::create(robot, drives, sim)->truth()), JPEG quality from
  /// sim.camera.
  static Result<std::unique_ptr<SimCamera>> create(const RobotConfig& robot, const DrivesConfig& drives,
                                                   const VisionConfig& vision, const SimConfig& sim);
  /// Any scene (tests, benchmarks). Its distractors are dropped.
  static Result<std::unique_ptr<SimCamera>> create(SceneSpec spec, SimCameraOptions options = {});

  ~SimCamera();
  SimCamera(const SimCamera&) = delete;
  SimCamera& operator=(const SimCamera&) = delete;

  /// Renders the frame at the true effector pose and writes its JPEG bytes into `jpeg`
  /// (capacity reused). Errors: non-finite pose, effector landmark outside the image.
  Result<void> render_jpeg(const Eigen::Vector2d& effector_mm, std::vector<std::uint8_t>& jpeg);
  /// Renders the frame (BGR, 8-bit) without encoding it; image() holds it until the next call.
  Result<void> render(const Eigen::Vector2d& effector_mm);
  const Image& image() const { return frame_; }

  /// The exact ground truth of a frame at this pose (allocates; not for the capture loop).
  Result<SceneTruth> truth(const Eigen::Vector2d& effector_mm) const { return scene_truth(spec_, effector_mm); }
  const SceneSpec& spec() const { return spec_; }
  const SimCameraOptions& options() const { return options_; }
  /// The camera bumped: turned (pan and tilt about its centre) so that the board point at the
  /// image centre moves by shift_px; the static layer is repainted (start-up cost, about a
  /// quarter second, allocates), the frames after it show the new view and truth() follows.
  Result<void> bump(const Eigen::Vector2d& shift_px);
  /// Frames rendered so far.
  std::uint64_t frames() const { return frames_; }

 private:
  SimCamera(SceneSpec spec, SimCameraOptions options, CameraModel camera);
  Result<void> build_static();
  /// The static layer (background, frame bars, pulleys, fixed landmarks), linear and developed.
  Result<void> paint_static_layer();
  /// develop()'s light, vignetting and blur kernels, for the pixels redrawn per frame.
  void build_optics();
  /// The sensor-noise samples and look-up table.
  void build_noise();
  void draw_cables_developed(int skip_x0, int skip_y0, int skip_x1, int skip_y1);
  Result<void> draw_effector_window(const Eigen::Vector2d& effector_mm);
  /// The pixels one effector frame changes (core) and what the blur reads around them (window).
  struct Window {
    int cx0, cy0, cx1, cy1;  ///< core
    int wx0, wy0, wx1, wy1;  ///< window
    int ww() const { return wx1 - wx0; }
    int wh() const { return wy1 - wy0; }
  };
  Result<Window> effector_window(const Eigen::Vector2d& effector_mm);
  float* window_at(const Window& w, int x, int y) {
    return window_.data() + (static_cast<std::size_t>(y - w.wy0) * w.ww() + (x - w.wx0)) * 3;
  }
  void draw_window_cables(const Window& w);
  Result<void> fill_window_effector(const Window& w, const Eigen::Vector2d& effector_mm);
  void develop_window(const Window& w);
  void quantise_window(const Window& w);

  /// Light and vignetting gains of develop(), as constants of a per-pixel formula.
  struct Optics {
    double gain = 1, gradient = 0, ux = 1, uy = 0, extent = 1, cx = 0, cy = 0, vignetting = 0, rc2 = 1;
    double light(double x, double y) const { return gain * (1.0 - gradient * (((x - cx) * ux + (y - cy) * uy) / extent + 0.5)); }
    double vignette(double x, double y) const { return 1.0 - vignetting * ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rc2; }
  };

  SceneSpec spec_;
  SimCameraOptions options_;
  Optics optics_;
  CameraModel camera_;
  int width_ = 0, height_ = 0;
  std::vector<float> static_linear_;   ///< static layer before light and optics (BGR float)
  std::vector<std::uint8_t> base_;     ///< static layer developed, no noise (BGR 8-bit)
  std::vector<std::uint8_t> occluder_; ///< coverage of the fixed landmarks (drawn over the cables), 0..255
  std::vector<std::uint8_t> noise_;    ///< quantised normal samples (1/16 sigma, +128), frame + margin
  std::vector<std::uint8_t> noise_lut_;///< [value * 256 + code] -> value + noise, saturated
  bool noisy_ = false;
  std::size_t noise_offset_ = 0;
  std::uint64_t rng_state_ = 0;
  std::uint64_t frames_ = 0;

  // Per-frame scratch (sized once).
  Image frame_;
  struct CablePoint {
    Eigen::Vector2d px;
    double half_width_px;
  };
  std::vector<CablePoint> cable_;
  std::vector<float> window_;
  std::vector<Eigen::Vector2d> outline_;
  std::vector<Eigen::Vector3d> world_;
  std::vector<float> blur_tmp_;
  std::vector<float> gauss_;           ///< defocus kernel (OpenCV's getGaussianKernel)
  std::vector<float> motion_;          ///< motion blur kernel, motion_size_ x motion_size_
  int motion_size_ = 0;
  CoverageRaster raster_;

  void* tj_ = nullptr;                 ///< tjhandle (turbojpeg.h stays out of this header)
  unsigned char* tj_buffer_ = nullptr;
  unsigned long tj_capacity_ = 0;
};

}  // namespace cdpr::sim
