// The landmarks' surroundings keep the truth exact: on uncompressed renders without blur and
// noise but with small pulley disks, strips 0-3 px from the sides, texture, shadows, light
// ramps, textured paper and a turned effector (and tilt, lens distortion, dim light), every
// side's edge read back from the pixels lies where the truth says. Also: the effector's turn in the truth, and the JPEG options.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/core/units.hpp"
#include "cdpr/sim/random_scene.hpp"
#include "cdpr/sim/scene.hpp"

namespace cdpr::sim {
namespace {

// A scene of the hardest surroundings, without what blurs a pixel's share of red (defocus,
// motion, noise) or covers it (crossing cables).
SceneSpec sharp(SceneCondition condition, std::uint64_t seed, Eigen::Vector2d& effector_mm) {
  RandomScene r = random_scene(seed, condition);
  effector_mm = r.effector_mm;
  SceneSpec& s = r.spec;
  s.defocus_sigma_px = 0;
  s.motion_blur_px = 0;
  s.read_noise_dn = 0;
  s.shot_noise_dn = 0;
  s.distractors = {};
  return s;
}

Image render(const SceneSpec& spec, const Eigen::Vector2d& eff) {
  static RenderScratch scratch;  // four renders per scene: reuse their memory
  auto f = render_scene(spec, eff, scratch);
  EXPECT_TRUE(f) << (f ? "" : f.error().message);
  return f ? f->image : Image{};
}

Eigen::Vector3d pixel(const Image& img, int x, int y) {
  const std::uint8_t* p = &img.bgr[(static_cast<std::size_t>(y) * img.width + x) * 3];
  return {double(p[0]), double(p[1]), double(p[2])};
}

// Each pixel's share of landmark paper, exactly as the rendering model composites it:
// pixel = light * (share * paper + (1 - share) * behind), so the difference between the render
// and the same scene with other paper is light * share * (paper difference), whatever lies
// behind; the same pair with every landmark 16 mm larger gives light * 1 * (paper difference) at
// the pixels near the edges. Their ratio is the share, with 8-bit rounding as the only loss.
struct ShareReader {
  Image a, b, a_big, b_big;

  ShareReader(SceneSpec spec, const Eigen::Vector2d& eff) {
    a = render(spec, eff);
    // Another paper colour, as far from the red as the light's headroom allows (no clipping).
    const Bgr red = spec.landmark_colour;
    spec.landmark_colour = Bgr{200, 200, 0};
    b = render(spec, eff);
    for (auto& f : spec.fixed_landmarks) f.size_mm += 16;
    spec.effector_size_mm += 16;
    b_big = render(spec, eff);
    spec.landmark_colour = red;
    a_big = render(spec, eff);
  }
  double share(int x, int y) const {
    const Eigen::Vector3d d = pixel(a, x, y) - pixel(b, x, y);
    const Eigen::Vector3d full = pixel(a_big, x, y) - pixel(b_big, x, y);
    return d.dot(full) / full.squaredNorm();
  }
};

struct EdgeStats {
  std::vector<double> column_residuals;  // measured - truth, px, one per row/column crossed
  std::vector<double> side_means;        // per side, the mean of its residuals
};

// The image of a landmark side: world ends a -> b (on the landmark's plane) through the camera,
// curved by the lens distortion if there is one.
struct Side {
  const CameraModel& cam;
  Eigen::Vector3d a, b;
  Eigen::Vector2d at(double t) const { return cam.project(a + t * (b - a)); }
  // The side's image coordinate v where its coordinate u is `c` (bisection: monotone along it).
  double v_at(int u, double c) const {
    double lo = 0, hi = 1;
    const bool rising = at(1)[u] > at(0)[u];
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      ((at(mid)[u] < c) == rising ? lo : hi) = mid;
    }
    return at(0.5 * (lo + hi))[1 - u];
  }
};

// One side, inside toward `centre`: per pixel column (or row, for a steep side) over the middle
// 70 % of the side, the share summed across the edge gives the edge's position at that column's
// centre exactly for a straight edge (its area over a 1 px column); a distorted edge's
// curvature adds well under 1e-4 px.
void measure_side(const ShareReader& r, const Side& side, const Eigen::Vector2d& centre, EdgeStats& out) {
  const Eigen::Vector2d p = side.at(0), q = side.at(1);
  const bool across_x = std::abs(q.x() - p.x()) >= std::abs(q.y() - p.y());  // a top/bottom side
  const int u = across_x ? 0 : 1, v = 1 - u;
  const double lo = std::min(p[u], q[u]), hi = std::max(p[u], q[u]), margin = 0.15 * (hi - lo);
  const bool inside_after = centre[v] > 0.5 * (p[v] + q[v]);  // interior at larger v
  std::vector<double> res;
  for (int c = static_cast<int>(std::ceil(lo + margin)); c <= static_cast<int>(std::floor(hi - margin)); ++c) {
    const double truth = side.v_at(u, c);
    const int first = static_cast<int>(std::floor(truth)) - 4, last = first + 9;
    double sum = 0;
    for (int k = first; k <= last; ++k) sum += across_x ? r.share(c, k) : r.share(k, c);
    const double measured = inside_after ? last + 0.5 - sum : first - 0.5 + sum;
    res.push_back(measured - truth);
  }
  double mean = 0;
  for (double e : res) mean += e / static_cast<double>(res.size());
  out.side_means.push_back(mean);
  out.column_residuals.insert(out.column_residuals.end(), res.begin(), res.end());
}

// The world corners of a landmark in the truth's image order (TL, TR, BR, BL), matched by
// projection, so the sides measured are the truth's.
std::array<Eigen::Vector3d, 4> world_corners(const CameraModel& cam, const LandmarkTruth& t, double turn_deg) {
  const double a = deg_to_rad(turn_deg), h = 0.5 * t.size_mm;
  const Eigen::Vector3d u(std::cos(a), std::sin(a), 0), v(-u.y(), u.x(), 0);
  const std::array<Eigen::Vector3d, 4> w{t.center_mm - h * u - h * v, t.center_mm + h * u - h * v,
                                         t.center_mm + h * u + h * v, t.center_mm - h * u + h * v};
  std::array<Eigen::Vector3d, 4> out{};
  for (int k = 0; k < 4; ++k) {
    for (const auto& c : w) {
      if ((cam.project(c) - t.corners_px[k]).norm() < 1e-9) out[k] = c;
    }
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e;
  return s / static_cast<double>(v.size());
}
double rms_of(const std::vector<double>& v) {
  double s = 0;
  for (double e : v) s += e * e;
  return std::sqrt(s / static_cast<double>(v.size()));
}

TEST(SceneSurroundings, EdgesReadFromThePixelsAreWhereTheTruthSays) {
  EdgeStats all;
  int sides = 0;
  for (SceneCondition c : {SceneCondition::surroundings, SceneCondition::tilt, SceneCondition::distortion,
                           SceneCondition::dim_gradient, SceneCondition::plane_offset, SceneCondition::light_noise}) {
    for (std::uint64_t seed : {11u, 12u}) {
      Eigen::Vector2d eff;
      const SceneSpec spec = sharp(c, seed, eff);
      // The scene really has the surroundings this test is about.
      ASSERT_FALSE(spec.side_strips.empty());
      ASSERT_GT(spec.paper.level_variation, 0.0);
      const ShareReader reader(spec, eff);
      auto truth = scene_truth(spec, eff);
      ASSERT_TRUE(truth);
      auto cam = CameraModel::create(spec.camera, spec.placement);
      ASSERT_TRUE(cam);
      EdgeStats scene;
      for (const auto& t : truth->landmarks) {
        const auto w = world_corners(*cam, t, t.name == "effector" ? spec.effector_rotation_deg : 0.0);
        for (int k = 0; k < 4; ++k) measure_side(reader, Side{*cam, w[k], w[(k + 1) % 4]}, t.center_px, scene);
        sides += 4;
      }
      std::printf("[ measured ] %s seed %d: edge bias %+.4f px, RMS per column %.4f px, worst side %.4f px\n",
                  std::string(condition_name(c)).c_str(), int(seed), mean_of(scene.column_residuals),
                  rms_of(scene.column_residuals),
                  *std::max_element(scene.side_means.begin(), scene.side_means.end(),
                                    [](double x, double y) { return std::abs(x) < std::abs(y); }));
      all.column_residuals.insert(all.column_residuals.end(), scene.column_residuals.begin(), scene.column_residuals.end());
      all.side_means.insert(all.side_means.end(), scene.side_means.begin(), scene.side_means.end());
    }
  }
  const double bias = mean_of(all.column_residuals), rms = rms_of(all.column_residuals);
  const double side_rms = rms_of(all.side_means);
  std::printf("[ measured ] %d sides, %zu columns: bias %+.5f px, RMS per column %.5f px, RMS of side means %.5f px\n",
              sides, all.column_residuals.size(), bias, rms, side_rms);
  EXPECT_LT(std::abs(bias), 0.005);
  EXPECT_LT(rms, 0.005);
  EXPECT_LT(side_rms, 0.005);
}

TEST(SceneSurroundings, TurnedEffectorTruthFollowsItsCorners) {
  SceneSpec s;
  s.effector_rotation_deg = 4.5;
  const Eigen::Vector2d eff(512.3, 401.7);
  auto truth = scene_truth(s, eff);
  ASSERT_TRUE(truth);
  auto cam = CameraModel::create(s.camera, s.placement);
  ASSERT_TRUE(cam);
  const LandmarkTruth& e = truth->landmarks.back();
  const double a = deg_to_rad(4.5), h = 55.5;
  const Eigen::Vector2d u(std::cos(a), std::sin(a)), v(-u.y(), u.x());
  // TL, TR, BR, BL of the turned square: its own (-,-), (+,-), (+,+), (-,+).
  const std::array<Eigen::Vector2d, 4> w{eff - h * u - h * v, eff + h * u - h * v, eff + h * u + h * v,
                                         eff - h * u + h * v};
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT((e.corners_px[k] - cam->project({w[k].x(), w[k].y(), 0.0})).norm(), 1e-9) << k;
  }
  // Turned by +4.5 degrees (x toward y): the top side falls to the right.
  EXPECT_NEAR(std::atan2(e.corners_px[1].y() - e.corners_px[0].y(), e.corners_px[1].x() - e.corners_px[0].x()), a, 1e-9);
}

TEST(SceneSurroundings, DefaultsChangeNothing) {
  // Every new field left unset, or set to its neutral value, draws the same bytes.
  SceneSpec s;
  s.read_noise_dn = 1.0;
  auto plain = render_scene(s, {470, 450});
  s.pulley_diameters_mm = {s.pulley_diameter_mm, s.pulley_diameter_mm, s.pulley_diameter_mm, s.pulley_diameter_mm};
  s.pulley_colours = {s.pulley_colour, s.pulley_colour, s.pulley_colour, s.pulley_colour};
  s.light_ramps.push_back({0, 30.0, 0.0, 100.0});
  auto neutral = render_scene(s, {470, 450});
  ASSERT_TRUE(plain && neutral);
  EXPECT_TRUE(plain->image.bgr == neutral->image.bgr);
}

TEST(SceneSurroundings, BadSurroundingsGiveClearErrors) {
  SceneSpec s;
  s.side_strips.push_back({});
  s.side_strips.back().landmark = 5;
  EXPECT_FALSE(scene_truth(s, {470, 450}));
  s = {};
  s.shadow_bands.push_back({});
  s.shadow_bands.back().width_px = 0;
  EXPECT_FALSE(render_scene(s, {470, 450}));
  s = {};
  s.pulley_diameters_mm[2] = -3.0;
  EXPECT_FALSE(scene_truth(s, {470, 450}));
  s = {};
  s.paper.level_variation = 0.9;
  s.paper.grain = 0.2;
  EXPECT_FALSE(scene_truth(s, {470, 450}));
}

// The sampling factors of the first SOF marker: luma, Cb, Cr as (h << 4 | v).
std::array<int, 3> sampling(const std::vector<std::uint8_t>& j) {
  for (std::size_t i = 2; i + 18 < j.size(); ++i) {
    if (j[i] == 0xFF && (j[i + 1] == 0xC0 || j[i + 1] == 0xC1 || j[i + 1] == 0xC2)) {
      return {j[i + 11], j[i + 14], j[i + 17]};
    }
  }
  return {0, 0, 0};
}

TEST(SceneSurroundings, JpegOptionsChooseEncoderSamplingAndQuality) {
  auto f = render_scene(SceneSpec{}, {470, 450});
  ASSERT_TRUE(f);
  const cv::Mat orig(f->image.height, f->image.width, CV_8UC3, f->image.bgr.data());
  using E = JpegOptions::Encoder;
  for (const auto& [enc, samp, luma] : {std::tuple{E::turbojpeg, 420, 0x22}, {E::turbojpeg, 422, 0x21}, {E::opencv, 420, 0x22}}) {
    auto j = encode_jpeg(f->image, JpegOptions{80, samp, enc});
    ASSERT_TRUE(j) << j.error().message;
    const auto sf = sampling(*j);
    EXPECT_EQ(sf[0], luma) << samp;
    EXPECT_EQ(sf[1], 0x11);
    EXPECT_EQ(sf[2], 0x11);
    const cv::Mat dec = cv::imdecode(*j, cv::IMREAD_COLOR);
    ASSERT_EQ(dec.cols, 1920);
    EXPECT_GT(cv::PSNR(orig, dec), 33.0);
  }
  auto q70 = encode_jpeg(f->image, JpegOptions{70, 420, E::turbojpeg});
  auto q95 = encode_jpeg(f->image, JpegOptions{95, 420, E::turbojpeg});
  ASSERT_TRUE(q70 && q95);
  EXPECT_LT(q70->size(), q95->size());
  // The old overload is the OpenCV 4:2:0 path, byte for byte.
  EXPECT_EQ(*encode_jpeg(f->image, 85), *encode_jpeg(f->image, JpegOptions{85, 420, E::opencv}));
  // OpenCV 4.6 cannot write 4:2:2; a newer one must write it.
  auto cv422 = encode_jpeg(f->image, JpegOptions{85, 422, E::opencv});
  if (cv422) {
    EXPECT_EQ(sampling(*cv422)[0], 0x21);
  }
  EXPECT_FALSE(encode_jpeg(f->image, JpegOptions{85, 444, E::turbojpeg}));
  EXPECT_FALSE(encode_jpeg(f->image, JpegOptions{0, 420, E::turbojpeg}));
}

}  // namespace
}  // namespace cdpr::sim
