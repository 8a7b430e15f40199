// The fast simulated webcam: a static layer rendered once by the scene renderer's own passes, and
// per frame only what moves (cables, platform, effector landmark), sensor noise and the JPEG.
#include "cdpr/sim/sim_camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>

#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <turbojpeg.h>

#include "cdpr/core/units.hpp"
#include "cdpr/sim/scene_frameset.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "render_layers.hpp"

namespace cdpr::sim {

using detail::project_outline;

namespace {

using Poly3 = std::vector<Eigen::Vector3d>;

// The same world outlines as scene.cpp draws (kept in step with it: the faithfulness test
// compares the frames).
void rectangle(const Eigen::Vector2d& c, double w, double h, double z, Poly3& p) {
  p.clear();
  for (const auto& [su, sv] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    p.emplace_back(c.x() + 0.5 * w * su, c.y() + 0.5 * h * sv, z);
  }
}

void disk(const Eigen::Vector2d& c, double diameter, Poly3& p) {
  const int n = std::clamp(static_cast<int>(diameter * 1.5), 16, 256);
  p.clear();
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    p.emplace_back(c.x() + 0.5 * diameter * std::cos(a), c.y() + 0.5 * diameter * std::sin(a), 0.0);
  }
}


std::uint64_t splitmix(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint8_t to_u8(double v) { return static_cast<std::uint8_t>(std::clamp(std::lrint(v), 0L, 255L)); }

// Coverage across a strip of half width hw at distance d from its centre line: the 1-px box
// filter exactly (axis-aligned edges), or box and optics blur as one Gaussian of sigma s.
double box_profile(double d, double hw) {
  return std::clamp(std::min(d + 0.5, hw) - std::max(d - 0.5, -hw), 0.0, 1.0);
}
double gauss_profile(double d, double hw, double s) {
  const double k = 1.0 / (std::sqrt(2.0) * s);
  return std::clamp(0.5 * (std::erf((hw - d) * k) + std::erf((hw + d) * k)), 0.0, 1.0);
}

// Every pixel near a cable polyline (image points with half widths) inside [x0, x1) x [y0, y1),
// with the distance to the centre line; each pixel belongs to the segment it projects onto.
template <class Plot>
void for_cable_pixels(std::span<const Eigen::Vector2d> px, std::span<const double> hw, double reach, int x0, int y0,
                      int x1, int y1, Plot&& plot) {
  for (std::size_t i = 0; i + 1 < px.size(); ++i) {
    const Eigen::Vector2d p0 = px[i], p1 = px[i + 1];
    const Eigen::Vector2d d = p1 - p0;
    const double len = d.norm();
    if (len < 1e-9) continue;
    const Eigen::Vector2d u = d / len;
    const double r = std::max(hw[i], hw[i + 1]) + reach;
    const bool last = i + 2 == px.size();
    const int ya = std::max(y0, static_cast<int>(std::floor(std::min(p0.y(), p1.y()) - r)));
    const int yb = std::min(y1 - 1, static_cast<int>(std::ceil(std::max(p0.y(), p1.y()) + r)));
    const double bx0 = std::min(p0.x(), p1.x()) - r, bx1 = std::max(p0.x(), p1.x()) + r;
    for (int y = ya; y <= yb; ++y) {
      double lo = bx0, hi = bx1;
      if (std::abs(u.y()) > 1e-6) {
        const double xc = p0.x() + (y - p0.y()) * u.x() / u.y();
        const double half = r / std::abs(u.y());
        lo = std::max(lo, xc - half);
        hi = std::min(hi, xc + half);
      }
      const int xa = std::max(x0, static_cast<int>(std::floor(lo)));
      const int xb = std::min(x1 - 1, static_cast<int>(std::ceil(hi)));
      for (int x = xa; x <= xb; ++x) {
        const double vx = x - p0.x(), vy = y - p0.y();
        const double t = (vx * u.x() + vy * u.y()) / len;
        if (t < 0.0 || t > 1.0 || (t == 1.0 && !last)) continue;
        const double dist = std::abs(u.x() * vy - u.y() * vx);
        plot(x, y, dist, hw[i] + t * (hw[i + 1] - hw[i]), u);
      }
    }
  }
}

// OpenCV's getGaussianKernel for float images (ksize = round(8 sigma + 1) | 1).
std::vector<float> gaussian_kernel(double sigma) {
  const int k = (static_cast<int>(std::lrint(sigma * 8 + 1)) | 1);
  std::vector<float> g(static_cast<std::size_t>(k));
  double sum = 0;
  for (int i = 0; i < k; ++i) {
    const double x = i - (k - 1) * 0.5;
    g[static_cast<std::size_t>(i)] = static_cast<float>(std::exp(-x * x / (2 * sigma * sigma)));
    sum += g[static_cast<std::size_t>(i)];
  }
  for (auto& v : g) v = static_cast<float>(v / sum);
  return g;
}

// Reflect-101 index (OpenCV's default border), for windows that touch the image border.
int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * n - 2 - i;
  return i;
}

}  // namespace

Result<std::unique_ptr<SimCamera>> SimCamera::create(const RobotConfig& robot_cfg, const DrivesConfig& drives,
                                                     const VisionConfig& vision, const SimConfig& sim) {
  auto robot = SimRobot::create(robot_cfg, drives, sim);
  if (!robot) return std::unexpected(robot.error());
  auto spec = category_spec(sim.camera.scene, 0, kFrameSetSeed);
  if (!spec) return std::unexpected(spec.error());
  const auto& anchors = robot->truth().robot().anchors_mm;
  Eigen::Vector2d lo = anchors[0], hi = anchors[0];
  for (int i = 0; i < 4; ++i) {
    spec->pulleys_mm[static_cast<std::size_t>(i)] = anchors[static_cast<std::size_t>(i)];
    lo = lo.cwiseMin(anchors[static_cast<std::size_t>(i)]);
    hi = hi.cwiseMax(anchors[static_cast<std::size_t>(i)]);
  }
  // The frame bars sit around the pulleys as in the default scene (30 mm beside, 50 mm above/below).
  spec->frame_min_mm = lo - Eigen::Vector2d(30, 50);
  spec->frame_max_mm = hi + Eigen::Vector2d(30, 50);
  spec->fixed_landmarks.clear();
  for (const auto& f : vision.fixed_landmarks) spec->fixed_landmarks.push_back({f.name, f.size_mm, f.center_mm});
  spec->effector_size_mm = vision.effector_size_mm;
  // The effector plane is the robot's, so the vision section that measures it must agree.
  spec->effector_plane_offset_mm = vision.effector_plane_offset_mm;
  SimCameraOptions options;
  options.jpeg_quality = sim.camera.jpeg_quality;
  options.seed = sim.seed;
  return create(std::move(*spec), options);
}

Result<std::unique_ptr<SimCamera>> SimCamera::create(SceneSpec spec, SimCameraOptions options) {
  if (options.jpeg_quality < 1 || options.jpeg_quality > 100) return fail("sim camera: JPEG quality must be 1..100");
  spec.distractors = DistractorSpec{};
  auto cam = CameraModel::create(spec.camera, spec.placement);
  if (!cam) return std::unexpected(cam.error());
  // The scene's own checks (landmarks in front of the camera and inside the image) at home.
  if (auto t = scene_truth(spec, 0.5 * (spec.pulleys_mm[0] + spec.pulleys_mm[2])); !t) {
    return std::unexpected(t.error());
  }
  std::unique_ptr<SimCamera> c(new SimCamera(std::move(spec), options, *cam));
  if (auto ok = c->build_static(); !ok) return std::unexpected(ok.error());
  // Warm up: the first frame sizes the per-frame buffers (the effector window gets room for a
  // platform half as large again as at home, for perspective), so frames do not allocate.
  const Eigen::Vector2d home = 0.5 * (c->spec_.pulleys_mm[0] + c->spec_.pulleys_mm[2]);
  const double side_px = 1.5 * c->spec_.platform_size_mm * c->camera_.scale_px_per_mm(c->spec_.effector_plane_offset_mm) +
                         4.0 * static_cast<double>(c->gauss_.size() + static_cast<std::size_t>(c->motion_size_) + 4);
  const auto reserve = static_cast<std::size_t>(side_px * side_px * 3);
  c->window_.reserve(reserve);
  c->blur_tmp_.reserve(reserve);
  if (auto ok = c->render(home); !ok) return std::unexpected(ok.error());
  c->frames_ = 0;
  return c;
}

SimCamera::SimCamera(SceneSpec spec, SimCameraOptions options, CameraModel camera)
    : spec_(std::move(spec)), options_(options), camera_(camera) {}

SimCamera::~SimCamera() {
  if (tj_buffer_ != nullptr) tjFree(tj_buffer_);
  if (tj_ != nullptr) tjDestroy(static_cast<tjhandle>(tj_));
}

Result<void> SimCamera::build_static() {
  width_ = spec_.camera.width_px;
  height_ = spec_.camera.height_px;
  if (auto ok = paint_static_layer(); !ok) return ok;
  build_optics();
  build_noise();
  rng_state_ = options_.seed ^ 0x51CA3E5ull;

  frame_.width = width_;
  frame_.height = height_;
  frame_.bgr.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3);
  tj_ = tjInitCompress();
  if (tj_ == nullptr) return fail("sim camera: turbojpeg compressor: " + std::string(tjGetErrorStr()));
  tj_capacity_ = tjBufSize(width_, height_, TJSAMP_420);
  tj_buffer_ = tjAlloc(static_cast<int>(tj_capacity_));
  if (tj_buffer_ == nullptr) return fail("sim camera: out of memory for the JPEG buffer");
  return {};
}

namespace {

// The placement turned by (dtx, dty) degrees of tilt about the camera's own centre (not about
// the target, as changing the tilts alone would: that orbits the camera and keeps the target on
// the principal point). The new target is where the turned optical axis meets the board.
Result<CameraPlacement> turned_about_centre(const CameraIntrinsics& intrinsics, const CameraPlacement& p0, double dtx,
                                            double dty) {
  auto m0 = CameraModel::create(intrinsics, p0);
  if (!m0) return std::unexpected(m0.error());
  const Eigen::Vector3d centre = -m0->rotation().transpose() * m0->translation_mm();
  CameraPlacement p = p0;
  p.tilt_x_deg += dtx;
  p.tilt_y_deg += dty;
  auto m = CameraModel::create(intrinsics, p);
  if (!m) return std::unexpected(m.error());
  const Eigen::Vector3d axis = m->rotation().row(2).transpose();
  if (std::abs(axis.z()) < 1e-6) return fail("the camera would look along the board");
  const double s = (p0.target_mm.z() - centre.z()) / axis.z();
  if (!(s > 0)) return fail("the camera would look away from the board");
  p.target_mm = centre + s * axis;
  p.distance_mm = s;
  return p;
}

}  // namespace

Result<void> SimCamera::bump(const Eigen::Vector2d& shift_px) {
  if (!shift_px.allFinite()) return fail("sim camera: bump: non-finite shift");
  // The tilts that move the image of the board point at the image centre by shift_px: two
  // Newton steps with finite-difference derivatives (the angles are a fraction of a degree).
  const CameraPlacement p0 = spec_.placement;
  const Eigen::Vector3d board_point = p0.target_mm;
  const auto image_after = [&](double dtx, double dty) -> Result<Eigen::Vector2d> {
    auto p = turned_about_centre(spec_.camera, p0, dtx, dty);
    if (!p) return std::unexpected(p.error());
    auto m = CameraModel::create(spec_.camera, *p);
    if (!m) return std::unexpected(m.error());
    return m->project(board_point);
  };
  auto start = image_after(0, 0);
  if (!start) return fail("sim camera: bump: " + start.error().message);
  const Eigen::Vector2d wanted = *start + shift_px;
  constexpr double kStep_deg = 0.01;
  Eigen::Vector2d d_deg = Eigen::Vector2d::Zero();
  for (int iter = 0; iter < 2; ++iter) {
    auto at = image_after(d_deg.x(), d_deg.y());
    auto ax = image_after(d_deg.x() + kStep_deg, d_deg.y());
    auto ay = image_after(d_deg.x(), d_deg.y() + kStep_deg);
    if (!at || !ax || !ay) return fail("sim camera: bump: the camera cannot be turned there");
    Eigen::Matrix2d j;
    j.col(0) = (*ax - *at) / kStep_deg;
    j.col(1) = (*ay - *at) / kStep_deg;
    if (std::abs(j.determinant()) < 1e-9) return fail("sim camera: bump: turning the camera does not move the image");
    d_deg += j.inverse() * (wanted - *at);
  }
  auto p = turned_about_centre(spec_.camera, p0, d_deg.x(), d_deg.y());
  if (!p) return fail("sim camera: bump: " + p.error().message);
  auto cam = CameraModel::create(spec_.camera, *p);
  if (!cam) return std::unexpected(cam.error());
  const CameraModel camera_before = camera_;
  spec_.placement = *p;
  camera_ = *cam;
  if (auto t = scene_truth(spec_, 0.5 * (spec_.pulleys_mm[0] + spec_.pulleys_mm[2])); !t) {
    spec_.placement = p0;
    camera_ = camera_before;
    return fail("sim camera: bump: " + t.error().message);
  }
  if (auto ok = paint_static_layer(); !ok) return ok;
  build_optics();
  return {};
}

Result<void> SimCamera::paint_static_layer() {
  const auto n_px = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  // Back to front as render_scene: background, frame bars, pulleys; the fixed landmarks too,
  // although render_scene draws them over the cables: the occluder mask puts them back on top.
  detail::Canvas canvas{width_, height_, {}};
  canvas.bgr.resize(n_px * 3);
  detail::paint_background(canvas, spec_, spec_.seed * 0x100000001B3ull + 1);
  Poly3 world;
  std::vector<Eigen::Vector2d> px;
  auto draw = [&](const Bgr& colour) -> Result<void> {
    if (auto ok = project_outline(camera_, world, px); !ok) return ok;
    detail::fill_polygon(canvas, raster_, px, colour);
    return {};
  };
  const Eigen::Vector2d lo = spec_.frame_min_mm, hi = spec_.frame_max_mm;
  const double bar = spec_.frame_bar_mm;
  const Eigen::Vector2d mid = 0.5 * (lo + hi), size = hi - lo;
  const std::array<std::array<double, 4>, 4> bars{{{mid.x(), lo.y() + 0.5 * bar, size.x(), bar},
                                                    {mid.x(), hi.y() - 0.5 * bar, size.x(), bar},
                                                    {lo.x() + 0.5 * bar, mid.y(), bar, size.y()},
                                                    {hi.x() - 0.5 * bar, mid.y(), bar, size.y()}}};
  for (const auto& b : bars) {
    rectangle({b[0], b[1]}, b[2], b[3], 0.0, world);
    if (auto ok = draw(spec_.frame_colour); !ok) return ok;
  }
  for (const auto& p : spec_.pulleys_mm) {
    disk(p, spec_.pulley_diameter_mm, world);
    if (auto ok = draw(spec_.pulley_colour); !ok) return ok;
  }
  occluder_.assign(n_px, 0);
  for (const auto& f : spec_.fixed_landmarks) {
    rectangle(f.center_mm, f.size_mm, f.size_mm, 0.0, world);
    if (auto ok = draw(spec_.landmark_colour); !ok) return ok;
    for (int r = 0; r < raster_.rows(); ++r) {
      for (int c = 0; c < raster_.cols(); ++c) {
        auto& o = occluder_[static_cast<std::size_t>(raster_.y0() + r) * width_ + raster_.x0() + c];
        o = std::max(o, to_u8(255.0 * raster_.at(c, r)));
      }
    }
  }
  static_linear_ = canvas.bgr;
  SceneSpec quiet = spec_;
  quiet.read_noise_dn = 0;
  quiet.shot_noise_dn = 0;
  Image developed;
  detail::develop(canvas, quiet, 0, developed);
  base_ = std::move(developed.bgr);
  return {};
}

void SimCamera::build_optics() {
  // develop()'s gains as formulas, for the pixels redrawn per frame.
  const double a = deg_to_rad(spec_.light_gradient_angle_deg);
  optics_.gain = spec_.light_gain;
  optics_.gradient = spec_.light_gradient;
  optics_.ux = std::cos(a);
  optics_.uy = std::sin(a);
  optics_.extent = std::abs(optics_.ux) * width_ + std::abs(optics_.uy) * height_;
  optics_.cx = 0.5 * (width_ - 1);
  optics_.cy = 0.5 * (height_ - 1);
  optics_.vignetting = spec_.vignetting;
  optics_.rc2 = optics_.cx * optics_.cx + optics_.cy * optics_.cy;
  if (spec_.defocus_sigma_px > 0) gauss_ = gaussian_kernel(spec_.defocus_sigma_px);
  if (spec_.motion_blur_px > 0) {
    // develop()'s motion kernel: the blur path as a 1 px bar, rasterised exactly.
    const double len = spec_.motion_blur_px;
    const int k = 2 * static_cast<int>(std::ceil(0.5 * len)) + 3;
    detail::Canvas kc{k, k, std::vector<float>(static_cast<std::size_t>(k * k * 3), 0.0f)};
    const double ma = deg_to_rad(spec_.motion_blur_angle_deg);
    const Eigen::Vector2d u(std::cos(ma), std::sin(ma)), n(-u.y(), u.x()), c(0.5 * (k - 1), 0.5 * (k - 1));
    const std::array<Eigen::Vector2d, 4> path{c - 0.5 * len * u - 0.5 * n, c + 0.5 * len * u - 0.5 * n,
                                              c + 0.5 * len * u + 0.5 * n, c - 0.5 * len * u + 0.5 * n};
    CoverageRaster r;
    detail::fill_polygon(kc, r, path, Bgr{1, 1, 1});
    motion_size_ = k;
    motion_.resize(static_cast<std::size_t>(k * k));
    double sum = 0;
    for (int i = 0; i < k * k; ++i) sum += kc.bgr[static_cast<std::size_t>(3 * i)];
    for (int i = 0; i < k * k; ++i) motion_[static_cast<std::size_t>(i)] = static_cast<float>(kc.bgr[static_cast<std::size_t>(3 * i)] / sum);
  }
}

void SimCamera::build_noise() {
  const auto n_px = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  // Sensor noise: normal samples quantised to 1/16 sigma (+-7.9 sigma), and per 8-bit value
  // the noisy value for each sample, so a frame's noise is one table look-up per byte.
  noisy_ = spec_.read_noise_dn > 0 || spec_.shot_noise_dn > 0;
  if (noisy_) {
    const std::size_t margin = 3 * 65536;
    cv::Mat normal(1, static_cast<int>(n_px * 3 + margin), CV_32F);
    cv::RNG rng(spec_.seed * 0x9E3779B97F4A7C15ull + 7);
    rng.fill(normal, cv::RNG::NORMAL, 0.0, 1.0);
    noise_.resize(n_px * 3 + margin);
    const float* s = normal.ptr<float>(0);
    for (std::size_t i = 0; i < noise_.size(); ++i) {
      noise_[i] = static_cast<std::uint8_t>(std::clamp(std::lrint(s[i] * 16.0f), -127L, 127L) + 128);
    }
    noise_lut_.resize(256 * 256);
    const double read2 = spec_.read_noise_dn * spec_.read_noise_dn;
    for (int v = 0; v < 256; ++v) {
      const double sigma = std::sqrt(read2 + spec_.shot_noise_dn * v);
      for (int q = 0; q < 256; ++q) noise_lut_[static_cast<std::size_t>(v * 256 + q)] = to_u8(v + (q - 128) / 16.0 * sigma);
    }
  }
}

Result<void> SimCamera::render(const Eigen::Vector2d& effector_mm) {
  if (!effector_mm.allFinite()) return fail("effector position must be finite");
  const double z = spec_.effector_plane_offset_mm;
  const Eigen::Vector3d eff(effector_mm.x(), effector_mm.y(), z);
  // The scene's own check: the effector landmark in front of the camera and 2 px inside the image.
  if (camera_.depth_mm(eff) <= 1.0) return fail("landmark effector is behind the camera");
  const double h = 0.5 * spec_.effector_size_mm;
  for (const auto& [sx, sy] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    const Eigen::Vector2d p = camera_.project(eff + Eigen::Vector3d(sx * h, sy * h, 0.0));
    if (!(p.x() >= 2.0 && p.y() >= 2.0 && p.x() <= width_ - 3.0 && p.y() <= height_ - 3.0)) {
      return fail("landmark effector is outside the image");
    }
  }
  ++frames_;
  // The static layer with this frame's noise (the moving parts get theirs as they are drawn).
  const std::size_t n = base_.size();
  if (noisy_) {
    noise_offset_ = static_cast<std::size_t>(splitmix(rng_state_) % (noise_.size() - n + 1));
    const std::uint8_t* src = base_.data();
    const std::uint8_t* nz = noise_.data() + noise_offset_;
    const std::uint8_t* lut = noise_lut_.data();
    std::uint8_t* dst = frame_.bgr.data();
    for (std::size_t i = 0; i < n; ++i) dst[i] = lut[(static_cast<std::size_t>(src[i]) << 8) | nz[i]];
  } else {
    std::memcpy(frame_.bgr.data(), base_.data(), n);
  }

  // Cable centre lines: straight in the image unless the lens bends them.
  const int pieces = camera_.intrinsics().has_distortion() ? 24 : 1;
  cable_.resize(static_cast<std::size_t>(4 * (pieces + 1)));
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d a(spec_.pulleys_mm[static_cast<std::size_t>(i)].x(), spec_.pulleys_mm[static_cast<std::size_t>(i)].y(), 0.0);
    Eigen::Vector2d d = (eff - a).head<2>();
    if (d.norm() < 1e-9) d = Eigen::Vector2d(1, 0);
    const Eigen::Vector2d nn = Eigen::Vector2d(-d.y(), d.x()).normalized() * (0.5 * spec_.cable_diameter_mm);
    const Eigen::Vector3d n3(nn.x(), nn.y(), 0.0);
    for (int k = 0; k <= pieces; ++k) {
      const Eigen::Vector3d p = a + (eff - a) * (static_cast<double>(k) / pieces);
      if (camera_.depth_mm(p) <= 1.0) return fail("a scene point is behind the camera");
      auto& cp = cable_[static_cast<std::size_t>(i * (pieces + 1) + k)];
      cp.px = camera_.project(p);
      cp.half_width_px = 0.5 * (camera_.project(p + n3) - camera_.project(p - n3)).norm();
    }
  }
  return draw_effector_window(effector_mm);
}

void SimCamera::draw_cables_developed(int skip_x0, int skip_y0, int skip_x1, int skip_y1) {
  if (!spec_.draw_cables) return;
  const double defocus2 = spec_.defocus_sigma_px * spec_.defocus_sigma_px;
  const bool blurred = spec_.defocus_sigma_px > 0 || spec_.motion_blur_px > 0;
  const double ma = deg_to_rad(spec_.motion_blur_angle_deg);
  const Eigen::Vector2d mu(std::cos(ma), std::sin(ma));
  const std::array<double, 3> colour{spec_.cable_colour.b, spec_.cable_colour.g, spec_.cable_colour.r};
  const int pieces = static_cast<int>(cable_.size() / 4) - 1;
  std::array<Eigen::Vector2d, 25> px{};
  std::array<double, 25> hw{};
  for (int i = 0; i < 4; ++i) {
    const int m = std::min(pieces + 1, 25);
    for (int k = 0; k < m; ++k) {
      px[static_cast<std::size_t>(k)] = cable_[static_cast<std::size_t>(i * (pieces + 1) + k)].px;
      hw[static_cast<std::size_t>(k)] = cable_[static_cast<std::size_t>(i * (pieces + 1) + k)].half_width_px;
    }
    // The blur across the cable: defocus, the pixel's box and the motion blur's cross component.
    const Eigen::Vector2d dir = (px[static_cast<std::size_t>(m - 1)] - px[0]).normalized();
    const double cross = dir.x() * mu.y() - dir.y() * mu.x();
    const double s = std::sqrt(defocus2 + 1.0 / 12.0 +
                               spec_.motion_blur_px * spec_.motion_blur_px / 12.0 * cross * cross);
    const double reach = blurred ? 3.5 * s + 1.0 : 1.0;
    for_cable_pixels(std::span(px.data(), static_cast<std::size_t>(m)), std::span(hw.data(), static_cast<std::size_t>(m)),
                     reach, 0, 0, width_, height_, [&](int x, int y, double dist, double half, const Eigen::Vector2d&) {
                       if (x >= skip_x0 && x < skip_x1 && y >= skip_y0 && y < skip_y1) return;
                       const std::size_t p = static_cast<std::size_t>(y) * width_ + x;
                       double a = blurred ? gauss_profile(dist, half, s) : box_profile(dist, half);
                       a *= 1.0 - occluder_[p] / 255.0;
                       if (a <= 1e-4) return;
                       const double g = optics_.light(x, y) * optics_.vignette(x, y);
                       for (int c = 0; c < 3; ++c) {
                         const double b = base_[3 * p + c];
                         const std::uint8_t v = to_u8(b + a * (g * colour[static_cast<std::size_t>(c)] - b));
                         frame_.bgr[3 * p + c] = noisy_ ? noise_lut_[(static_cast<std::size_t>(v) << 8) | noise_[noise_offset_ + 3 * p + c]] : v;
                       }
                     });
  }
}

Result<SimCamera::Window> SimCamera::effector_window(const Eigen::Vector2d& effector_mm) {
  const double z = spec_.effector_plane_offset_mm;
  // The platform's outline bounds everything it and the landmark change (the landmark is smaller).
  rectangle(effector_mm, spec_.platform_size_mm, spec_.platform_size_mm, z, world_);
  if (auto ok = project_outline(camera_, world_, outline_); !ok) return std::unexpected(ok.error());
  double minx = 1e300, miny = 1e300, maxx = -1e300, maxy = -1e300;
  for (const auto& p : outline_) {
    minx = std::min(minx, p.x()), maxx = std::max(maxx, p.x());
    miny = std::min(miny, p.y()), maxy = std::max(maxy, p.y());
  }
  rectangle(effector_mm, spec_.effector_size_mm, spec_.effector_size_mm, z, world_);
  if (auto ok = project_outline(camera_, world_, outline_); !ok) return std::unexpected(ok.error());
  for (const auto& p : outline_) {
    minx = std::min(minx, p.x()), maxx = std::max(maxx, p.x());
    miny = std::min(miny, p.y()), maxy = std::max(maxy, p.y());
  }
  const int kg = static_cast<int>(gauss_.size()) / 2, km = motion_size_ / 2;
  const int spread = kg + km + 1;  // how far the optics carry a change
  Window w;
  w.cx0 = std::max(0, static_cast<int>(std::floor(minx)) - spread - 1);
  w.cy0 = std::max(0, static_cast<int>(std::floor(miny)) - spread - 1);
  w.cx1 = std::min(width_, static_cast<int>(std::ceil(maxx)) + spread + 2);
  w.cy1 = std::min(height_, static_cast<int>(std::ceil(maxy)) + spread + 2);
  w.wx0 = std::max(0, w.cx0 - spread), w.wy0 = std::max(0, w.cy0 - spread);
  w.wx1 = std::min(width_, w.cx1 + spread), w.wy1 = std::min(height_, w.cy1 + spread);
  return w;
}

Result<void> SimCamera::draw_effector_window(const Eigen::Vector2d& effector_mm) {
  auto win = effector_window(effector_mm);
  if (!win) return std::unexpected(win.error());
  const Window& w = *win;
  const int ww = w.ww(), wh = w.wh();
  draw_cables_developed(w.cx0, w.cy0, w.cx1, w.cy1);
  window_.resize(static_cast<std::size_t>(ww) * wh * 3);
  for (int y = 0; y < wh; ++y) {
    std::memcpy(window_.data() + static_cast<std::size_t>(y) * ww * 3,
                static_linear_.data() + (static_cast<std::size_t>(w.wy0 + y) * width_ + w.wx0) * 3,
                static_cast<std::size_t>(ww) * 3 * sizeof(float));
  }
  // Back to front as render_scene, in linear light: cables, platform, effector landmark.
  draw_window_cables(w);
  if (auto ok = fill_window_effector(w, effector_mm); !ok) return ok;
  develop_window(w);
  quantise_window(w);
  return {};
}

void SimCamera::draw_window_cables(const Window& w) {
  if (!spec_.draw_cables) return;
  const int pieces = static_cast<int>(cable_.size() / 4) - 1;
  std::array<Eigen::Vector2d, 25> px{};
  std::array<double, 25> hw{};
  const float cb = static_cast<float>(spec_.cable_colour.b), cg = static_cast<float>(spec_.cable_colour.g),
              cr = static_cast<float>(spec_.cable_colour.r);
  for (int i = 0; i < 4; ++i) {
    const int m = std::min(pieces + 1, 25);
    for (int k = 0; k < m; ++k) {
      px[static_cast<std::size_t>(k)] = cable_[static_cast<std::size_t>(i * (pieces + 1) + k)].px;
      hw[static_cast<std::size_t>(k)] = cable_[static_cast<std::size_t>(i * (pieces + 1) + k)].half_width_px;
    }
    for_cable_pixels(std::span(px.data(), static_cast<std::size_t>(m)), std::span(hw.data(), static_cast<std::size_t>(m)),
                     1.0, w.wx0, w.wy0, w.wx1, w.wy1, [&](int x, int y, double dist, double half, const Eigen::Vector2d&) {
                       const float a = static_cast<float>(box_profile(dist, half) *
                                                          (1.0 - occluder_[static_cast<std::size_t>(y) * width_ + x] / 255.0));
                       if (a <= 0.0f) return;
                       float* p = window_at(w, x, y);
                       p[0] += a * (cb - p[0]);
                       p[1] += a * (cg - p[1]);
                       p[2] += a * (cr - p[2]);
                     });
  }
}

Result<void> SimCamera::fill_window_effector(const Window& w, const Eigen::Vector2d& effector_mm) {
  const double z = spec_.effector_plane_offset_mm;
  auto fill = [&](const Bgr& colour, bool under_fixed) {
    raster_.rasterize(outline_, width_, height_);
    const float cb = static_cast<float>(colour.b), cg = static_cast<float>(colour.g), cr = static_cast<float>(colour.r);
    for (int r = 0; r < raster_.rows(); ++r) {
      const int y = raster_.y0() + r;
      if (y < w.wy0 || y >= w.wy1) continue;
      for (int c = 0; c < raster_.cols(); ++c) {
        const int x = raster_.x0() + c;
        if (x < w.wx0 || x >= w.wx1) continue;
        float a = static_cast<float>(raster_.at(c, r));
        if (under_fixed) a *= 1.0f - occluder_[static_cast<std::size_t>(y) * width_ + x] / 255.0f;
        if (a <= 0.0f) continue;
        float* p = window_at(w, x, y);
        p[0] += a * (cb - p[0]);
        p[1] += a * (cg - p[1]);
        p[2] += a * (cr - p[2]);
      }
    }
  };
  rectangle(effector_mm, spec_.platform_size_mm, spec_.platform_size_mm, z, world_);
  if (auto ok = project_outline(camera_, world_, outline_); !ok) return ok;
  fill(spec_.platform_colour, true);
  rectangle(effector_mm, spec_.effector_size_mm, spec_.effector_size_mm, z, world_);
  if (auto ok = project_outline(camera_, world_, outline_); !ok) return ok;
  fill(spec_.landmark_colour, false);
  return {};
}

void SimCamera::develop_window(const Window& w) {
  const int ww = w.ww(), wh = w.wh();
  const int kg = static_cast<int>(gauss_.size()) / 2, km = motion_size_ / 2;
  // develop() on the window: light, defocus, motion blur, vignetting (same order).
  if (optics_.gain != 1.0 || optics_.gradient != 0.0) {
    for (int y = w.wy0; y < w.wy1; ++y) {
      for (int x = w.wx0; x < w.wx1; ++x) {
        const float g = static_cast<float>(optics_.light(x, y));
        float* p = window_at(w, x, y);
        p[0] *= g, p[1] *= g, p[2] *= g;
      }
    }
  }
  const std::size_t wn = window_.size();
  blur_tmp_.resize(wn);
  if (!gauss_.empty()) {
    // Separable, rows then columns, borders reflected where the window is the image's edge.
    for (int y = 0; y < wh; ++y) {
      for (int x = 0; x < ww; ++x) {
        float acc[3] = {0, 0, 0};
        for (int k = -kg; k <= kg; ++k) {
          const int xx = reflect101(w.wx0 + x + k, width_) - w.wx0;
          const float* p = window_.data() + (static_cast<std::size_t>(y) * ww + std::clamp(xx, 0, ww - 1)) * 3;
          const float kw = gauss_[static_cast<std::size_t>(k + kg)];
          acc[0] += kw * p[0], acc[1] += kw * p[1], acc[2] += kw * p[2];
        }
        float* o = blur_tmp_.data() + (static_cast<std::size_t>(y) * ww + x) * 3;
        o[0] = acc[0], o[1] = acc[1], o[2] = acc[2];
      }
    }
    for (int y = 0; y < wh; ++y) {
      for (int x = 0; x < ww; ++x) {
        float acc[3] = {0, 0, 0};
        for (int k = -kg; k <= kg; ++k) {
          const int yy = reflect101(w.wy0 + y + k, height_) - w.wy0;
          const float* p = blur_tmp_.data() + (static_cast<std::size_t>(std::clamp(yy, 0, wh - 1)) * ww + x) * 3;
          const float kw = gauss_[static_cast<std::size_t>(k + kg)];
          acc[0] += kw * p[0], acc[1] += kw * p[1], acc[2] += kw * p[2];
        }
        float* o = window_.data() + (static_cast<std::size_t>(y) * ww + x) * 3;
        o[0] = acc[0], o[1] = acc[1], o[2] = acc[2];
      }
    }
  }
  if (motion_size_ > 0) {
    std::memcpy(blur_tmp_.data(), window_.data(), wn * sizeof(float));
    for (int y = 0; y < wh; ++y) {
      for (int x = 0; x < ww; ++x) {
        float acc[3] = {0, 0, 0};
        for (int j = 0; j < motion_size_; ++j) {
          const int yy = std::clamp(reflect101(w.wy0 + y + j - km, height_) - w.wy0, 0, wh - 1);
          for (int i = 0; i < motion_size_; ++i) {
            const float kw = motion_[static_cast<std::size_t>(j * motion_size_ + i)];
            if (kw == 0.0f) continue;
            const int xx = std::clamp(reflect101(w.wx0 + x + i - km, width_) - w.wx0, 0, ww - 1);
            const float* p = blur_tmp_.data() + (static_cast<std::size_t>(yy) * ww + xx) * 3;
            acc[0] += kw * p[0], acc[1] += kw * p[1], acc[2] += kw * p[2];
          }
        }
        float* o = window_.data() + (static_cast<std::size_t>(y) * ww + x) * 3;
        o[0] = acc[0], o[1] = acc[1], o[2] = acc[2];
      }
    }
  }
}

void SimCamera::quantise_window(const Window& w) {
  // Vignetting, quantisation (as convertTo: round to nearest, saturate) and noise, core only.
  for (int y = w.cy0; y < w.cy1; ++y) {
    for (int x = w.cx0; x < w.cx1; ++x) {
      const float g = optics_.vignetting > 0 ? static_cast<float>(optics_.vignette(x, y)) : 1.0f;
      const float* p = window_at(w, x, y);
      const std::size_t o = (static_cast<std::size_t>(y) * width_ + x) * 3;
      for (int c = 0; c < 3; ++c) {
        const std::uint8_t v = cv::saturate_cast<std::uint8_t>(p[c] * g);
        frame_.bgr[o + c] = noisy_ ? noise_lut_[(static_cast<std::size_t>(v) << 8) | noise_[noise_offset_ + o + c]] : v;
      }
    }
  }
}

Result<void> SimCamera::render_jpeg(const Eigen::Vector2d& effector_mm, std::vector<std::uint8_t>& jpeg) {
  if (auto ok = render(effector_mm); !ok) return ok;
  unsigned long size = tj_capacity_;
  if (tjCompress2(static_cast<tjhandle>(tj_), frame_.bgr.data(), width_, 0, height_, TJPF_BGR, &tj_buffer_, &size,
                  TJSAMP_420, options_.jpeg_quality, TJFLAG_NOREALLOC) != 0) {
    return fail("sim camera: JPEG encoding failed: " + std::string(tjGetErrorStr2(static_cast<tjhandle>(tj_))));
  }
  // A quarter to spare the first time, so the next frames (a few per cent larger or smaller)
  // reuse the capacity.
  if (jpeg.capacity() < size) jpeg.reserve(size + size / 4);
  jpeg.assign(tj_buffer_, tj_buffer_ + size);
  return {};
}

}  // namespace cdpr::sim
