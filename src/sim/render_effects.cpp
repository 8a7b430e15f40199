// The passes of the renderer that work on whole images (OpenCV): background texture, light,
// optics and sensor. Geometry (and the ground truth) lives in scene.cpp.
#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cdpr/core/units.hpp"
#include "render_layers.hpp"

namespace cdpr::sim::detail {

namespace {

cv::Mat as_mat(Canvas& c) { return cv::Mat(c.height, c.width, CV_32FC3, c.bgr.data()); }

// A smooth random field in [-1, 1]: uniform noise on a coarse grid, interpolated up (into `up`,
// reused when it has the size), returned as a view of it.
cv::Mat random_field(int width, int height, int cell_px, cv::RNG& rng, cv::Mat& up) {
  const int gw = std::max(2, width / cell_px + 2);
  const int gh = std::max(2, height / cell_px + 2);
  cv::Mat grid(gh, gw, CV_32F);
  rng.fill(grid, cv::RNG::UNIFORM, -1.0, 1.0);
  cv::resize(grid, up, cv::Size(gw * cell_px, gh * cell_px), 0, 0, cv::INTER_CUBIC);
  // A view, not a copy: the same values, without another 8 MB to allocate, fault in and fill.
  return up(cv::Rect(cell_px, cell_px, width, height));
}

}  // namespace

// Fresh memory costs a page fault per 4 KB, and on a virtual machine the faults of a 1080p
// render's ~100 MB of planes take longer than the render's arithmetic; these are reused.
struct EffectsScratch {
  std::array<cv::Mat, 3> up;
  cv::Mat partial, field, noise;
};

void EffectsScratchDeleter::operator()(EffectsScratch* s) const { delete s; }

EffectsScratchPtr make_effects_scratch() { return EffectsScratchPtr(new EffectsScratch); }

void paint_background(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed, EffectsScratch* scratch) {
  EffectsScratch local;
  EffectsScratch& s = scratch != nullptr ? *scratch : local;
  cv::RNG rng(seed);
  // Blotches of a painted board, a medium mottle and a faint grain; all scale the colour. The
  // grain is kept faint because it is what JPEG pays most for (the set must stay a few MB).
  const cv::Mat coarse = random_field(canvas.width, canvas.height, 128, rng, s.up[0]);
  const cv::Mat medium = random_field(canvas.width, canvas.height, 20, rng, s.up[1]);
  const cv::Mat fine = random_field(canvas.width, canvas.height, 5, rng, s.up[2]);
  // 0.6 coarse + 0.3 medium + 0.1 fine, evaluated as OpenCV's MatExpr does it (addWeighted of
  // the first two, then scaleAdd of the third), into reused planes.
  cv::addWeighted(coarse, 0.6, medium, 0.3, 0.0, s.partial);
  cv::scaleAdd(fine, 0.1, s.partial, s.field);
  cv::Mat& field = s.field;
  field *= spec.background_texture;
  const float b = static_cast<float>(spec.background_colour.b);
  const float g = static_cast<float>(spec.background_colour.g);
  const float r = static_cast<float>(spec.background_colour.r);
  for (int y = 0; y < canvas.height; ++y) {
    const float* pt = field.ptr<float>(y);
    float* out = canvas.bgr.data() + static_cast<std::ptrdiff_t>(y) * canvas.width * 3;
    for (int x = 0; x < canvas.width; ++x) {
      const float m = 1.0f + pt[x];
      out[3 * x + 0] = b * m;
      out[3 * x + 1] = g * m;
      out[3 * x + 2] = r * m;
    }
  }
}

void fill_polygon(Canvas& canvas, CoverageRaster& raster, std::span<const Eigen::Vector2d> polygon_px,
                  const Bgr& colour) {
  raster.rasterize(polygon_px, canvas.width, canvas.height);
  const float cb = static_cast<float>(colour.b);
  const float cg = static_cast<float>(colour.g);
  const float cr = static_cast<float>(colour.r);
  for (int r = 0; r < raster.rows(); ++r) {
    float* row = canvas.bgr.data() + (static_cast<std::ptrdiff_t>(raster.y0() + r) * canvas.width + raster.x0()) * 3;
    for (int c = 0; c < raster.cols(); ++c) {
      const float a = static_cast<float>(raster.at(c, r));
      if (a <= 0.0f) continue;
      float* p = row + 3 * c;
      p[0] += a * (cb - p[0]);
      p[1] += a * (cg - p[1]);
      p[2] += a * (cr - p[2]);
    }
  }
}

void develop(Canvas& canvas, const SceneSpec& spec, std::uint64_t seed, Image& out, EffectsScratch* scratch) {
  cv::Mat img = as_mat(canvas);
  const int w = canvas.width, h = canvas.height;
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);

  // Illumination: overall gain and a linear fall-off across the image.
  if (spec.light_gain != 1.0 || spec.light_gradient != 0.0) {
    const double a = deg_to_rad(spec.light_gradient_angle_deg);
    const double ux = std::cos(a), uy = std::sin(a);
    const double extent = std::abs(ux) * w + std::abs(uy) * h;
    for (int y = 0; y < h; ++y) {
      float* p = img.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        const double t = ((x - cx) * ux + (y - cy) * uy) / extent + 0.5;  // 0..1 along the fall
        const float gain = static_cast<float>(spec.light_gain * (1.0 - spec.light_gradient * t));
        p[3 * x] *= gain;
        p[3 * x + 1] *= gain;
        p[3 * x + 2] *= gain;
      }
    }
  }
  // Optics: symmetric kernels, so straight edges stay where the truth says (corners round off).
  if (spec.defocus_sigma_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), spec.defocus_sigma_px);
  if (spec.motion_blur_px > 0) {
    const double len = spec.motion_blur_px;
    const int k = 2 * static_cast<int>(std::ceil(0.5 * len)) + 3;
    Canvas kc{k, k, std::vector<float>(static_cast<std::size_t>(k * k * 3), 0.0f)};
    const double a = deg_to_rad(spec.motion_blur_angle_deg);
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    const Eigen::Vector2d n(-u.y(), u.x());
    const Eigen::Vector2d c(0.5 * (k - 1), 0.5 * (k - 1));
    // The blur path as a 1 px wide bar, rasterised exactly (sub-pixel lengths are honoured).
    const std::array<Eigen::Vector2d, 4> bar{c - 0.5 * len * u - 0.5 * n, c + 0.5 * len * u - 0.5 * n,
                                             c + 0.5 * len * u + 0.5 * n, c - 0.5 * len * u + 0.5 * n};
    CoverageRaster raster;
    fill_polygon(kc, raster, bar, Bgr{1, 1, 1});
    cv::Mat kernel(k, k, CV_32F);
    for (int i = 0; i < k * k; ++i) kernel.at<float>(i / k, i % k) = kc.bgr[static_cast<std::size_t>(3 * i)];
    kernel /= cv::sum(kernel)[0];
    cv::filter2D(img, img, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
  }
  if (spec.vignetting > 0) {
    const double rc2 = cx * cx + cy * cy;
    for (int y = 0; y < h; ++y) {
      float* p = img.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / rc2;
        const float gain = static_cast<float>(1.0 - spec.vignetting * r2);
        p[3 * x] *= gain;
        p[3 * x + 1] *= gain;
        p[3 * x + 2] *= gain;
      }
    }
  }
  // Sensor noise: read noise plus shot noise growing with the signal.
  if (spec.read_noise_dn > 0 || spec.shot_noise_dn > 0) {
    cv::RNG rng(seed);
    cv::Mat local;
    cv::Mat& noise = scratch != nullptr ? scratch->noise : local;
    noise.create(h, w, CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    const float read2 = static_cast<float>(spec.read_noise_dn * spec.read_noise_dn);
    const float shot = static_cast<float>(spec.shot_noise_dn);
    for (int y = 0; y < h; ++y) {
      float* p = img.ptr<float>(y);
      const float* q = noise.ptr<float>(y);
      for (int i = 0; i < 3 * w; ++i) p[i] += q[i] * std::sqrt(read2 + shot * std::max(p[i], 0.0f));
    }
  }
  out.width = w;
  out.height = h;
  out.bgr.resize(static_cast<std::size_t>(w) * h * 3);
  cv::Mat dst(h, w, CV_8UC3, out.bgr.data());
  img.convertTo(dst, CV_8UC3);  // rounds and saturates
}

}  // namespace cdpr::sim::detail
