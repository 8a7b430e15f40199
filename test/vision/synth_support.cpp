#include "synth.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace cdpr::vision::test {

Quad square(Point2 c, double side_px, double a) {
  const double h = side_px / 2, ca = std::cos(a), sa = std::sin(a);
  Quad q;
  const double xs[4] = {-h, h, h, -h}, ys[4] = {-h, -h, h, h};
  for (int i = 0; i < 4; ++i) q[static_cast<std::size_t>(i)] = {c.x + ca * xs[i] - sa * ys[i], c.y + sa * xs[i] + ca * ys[i]};
  return q;
}

namespace {

// Generic coverage painter: `inside(x, y)` and a signed distance bound for quick accept/reject.
template <class Dist>
void paint(cv::Mat& img, double x0, double y0, double x1, double y1, cv::Scalar c, Dist dist) {
  const int ix0 = std::max(0, static_cast<int>(std::floor(x0)) - 1), iy0 = std::max(0, static_cast<int>(std::floor(y0)) - 1);
  const int ix1 = std::min(img.cols - 1, static_cast<int>(std::ceil(x1)) + 1), iy1 = std::min(img.rows - 1, static_cast<int>(std::ceil(y1)) + 1);
  constexpr int kS = 16;
  for (int y = iy0; y <= iy1; ++y) {
    auto* row = img.ptr<cv::Vec3d>(y);
    for (int x = ix0; x <= ix1; ++x) {
      const double d = dist(double(x), double(y));
      double cov;
      if (d < -0.75) {
        cov = 1;
      } else if (d > 0.75) {
        cov = 0;
      } else {
        int n = 0;
        for (int j = 0; j < kS; ++j) {
          for (int i = 0; i < kS; ++i) {
            const double sx = x - 0.5 + (i + 0.5) / kS, sy = y - 0.5 + (j + 0.5) / kS;
            if (dist(sx, sy) < 0) ++n;
          }
        }
        cov = double(n) / (kS * kS);
      }
      if (cov > 0) {
        for (int ch = 0; ch < 3; ++ch) row[x][ch] = (1 - cov) * row[x][ch] + cov * c[ch];
      }
    }
  }
}

}  // namespace

void paint_quad(cv::Mat& img, const Quad& q, cv::Scalar bgr) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (auto p : q) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  paint(img, x0, y0, x1, y1, bgr, [&](double x, double y) {
    double d = -1e9;
    for (std::size_t k = 0; k < 4; ++k) {
      const Point2 a = q[k], b = q[(k + 1) % 4];
      const double L = std::hypot(b.x - a.x, b.y - a.y);
      const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;  // outward (clockwise on screen)
      d = std::max(d, nx * (x - a.x) + ny * (y - a.y));
    }
    return d;
  });
}

void paint_disk(cv::Mat& img, Point2 c, double r, cv::Scalar bgr) {
  paint(img, c.x - r, c.y - r, c.x + r, c.y + r, bgr, [&](double x, double y) { return std::hypot(x - c.x, y - c.y) - r; });
}

void paint_line(cv::Mat& img, Point2 a, Point2 b, double w, cv::Scalar bgr) {
  const double L = std::hypot(b.x - a.x, b.y - a.y);
  const double nx = (b.y - a.y) / L, ny = -(b.x - a.x) / L;
  paint(img, std::min(a.x, b.x) - w, std::min(a.y, b.y) - w, std::max(a.x, b.x) + w, std::max(a.y, b.y) + w, bgr,
        [&](double x, double y) { return std::abs(nx * (x - a.x) + ny * (y - a.y)) - w / 2; });
}

cv::Mat background(int w, int h, cv::Scalar bgr) { return cv::Mat(h, w, CV_64FC3, bgr); }

cv::Mat finish(const cv::Mat& img, double blur_sigma, double noise_sigma, std::uint64_t seed) {
  cv::Mat f = img.clone();
  if (blur_sigma > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur_sigma);
  if (noise_sigma > 0) {
    cv::Mat n(f.size(), CV_64FC3);
    cv::RNG rng(seed);
    rng.fill(n, cv::RNG::NORMAL, 0, noise_sigma);
    f += n;
  }
  cv::Mat out;
  f.convertTo(out, CV_8UC3);
  return out;
}

BgrView bgr_view(const cv::Mat& m) {
  return BgrView{m.data, m.cols, m.rows, static_cast<std::ptrdiff_t>(m.step), m.channels()};
}

YCbCrView Planes::view() const {
  YCbCrView v;
  v.y = {y.data, y.cols, y.rows, static_cast<std::ptrdiff_t>(y.step)};
  v.cb = {cb.data, cb.cols, cb.rows, static_cast<std::ptrdiff_t>(cb.step)};
  v.cr = {cr.data, cr.cols, cr.rows, static_cast<std::ptrdiff_t>(cr.step)};
  return v;
}

Planes to_ycbcr420(const cv::Mat& bgr8) {
  Planes p;
  p.y.create(bgr8.rows, bgr8.cols, CV_8UC1);
  cv::Mat cbf(bgr8.rows, bgr8.cols, CV_64F), crf(bgr8.rows, bgr8.cols, CV_64F);
  for (int y = 0; y < bgr8.rows; ++y) {
    for (int x = 0; x < bgr8.cols; ++x) {
      const cv::Vec3b c = bgr8.at<cv::Vec3b>(y, x);
      const double B = c[0], G = c[1], R = c[2];
      p.y.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(0.299 * R + 0.587 * G + 0.114 * B);
      cbf.at<double>(y, x) = 128 - 0.168736 * R - 0.331264 * G + 0.5 * B;
      crf.at<double>(y, x) = 128 + 0.5 * R - 0.418688 * G - 0.081312 * B;
    }
  }
  cv::Mat cb2, cr2;
  cv::resize(cbf, cb2, cv::Size((bgr8.cols + 1) / 2, (bgr8.rows + 1) / 2), 0, 0, cv::INTER_AREA);
  cv::resize(crf, cr2, cv::Size((bgr8.cols + 1) / 2, (bgr8.rows + 1) / 2), 0, 0, cv::INTER_AREA);
  cb2.convertTo(p.cb, CV_8U);
  cr2.convertTo(p.cr, CV_8U);
  return p;
}

}  // namespace cdpr::vision::test
