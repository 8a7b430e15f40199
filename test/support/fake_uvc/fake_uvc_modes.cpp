// The C920's mode table and the nearest-mode rules uvcvideo applies (S_FMT: the requested
// format or else the default one, the frame size nearest by area; S_PARM: the nearest interval).
#include <linux/videodev2.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "fake_uvc_modes.hpp"

namespace cdpr::test::fake_uvc {

std::vector<Mode> c920_modes() {
  const std::vector<Interval> mjpg_rates{{1, 30}, {1, 24}, {1, 20}, {1, 15}, {1, 10}, {2, 15}, {1, 5}};
  const std::vector<Interval> vga_rates = mjpg_rates;
  // MJPG first: uvcvideo's default format is the first one the camera describes.
  return {
      {V4L2_PIX_FMT_MJPEG, 1920, 1080, mjpg_rates},
      {V4L2_PIX_FMT_MJPEG, 1280, 720, mjpg_rates},
      {V4L2_PIX_FMT_MJPEG, 640, 480, mjpg_rates},
      {V4L2_PIX_FMT_MJPEG, 320, 240, mjpg_rates},
      {V4L2_PIX_FMT_YUYV, 640, 480, vga_rates},
      {V4L2_PIX_FMT_YUYV, 320, 240, vga_rates},
      {V4L2_PIX_FMT_YUYV, 1280, 720, {{1, 10}, {2, 15}, {1, 5}}},
      {V4L2_PIX_FMT_YUYV, 1920, 1080, {{1, 5}}},
  };
}

std::size_t nearest_mode(const std::vector<Mode>& modes, std::uint32_t fourcc, int width_px, int height_px) {
  bool have_format = false;
  for (const Mode& m : modes) have_format = have_format || m.fourcc == fourcc;
  const std::uint32_t use = have_format ? fourcc : modes.front().fourcc;
  std::size_t best = 0;
  long long best_d = -1;
  for (std::size_t i = 0; i < modes.size(); ++i) {
    if (modes[i].fourcc != use) continue;
    // uvc_v4l2_try_format: d = w*h + rw*rh - 2*min(w,rw)*min(h,rh) (area not covered by both).
    const long long w = modes[i].width_px, h = modes[i].height_px;
    const long long overlap = std::min<long long>(w, width_px) * std::min<long long>(h, height_px);
    const long long d = w * h + static_cast<long long>(width_px) * height_px - 2 * overlap;
    if (best_d < 0 || d < best_d) best = i, best_d = d;
  }
  return best;
}

Interval nearest_interval(const Mode& mode, Interval wanted) {
  if (wanted.numerator == 0 || wanted.denominator == 0) return mode.intervals.front();
  const double want_s = static_cast<double>(wanted.numerator) / wanted.denominator;
  Interval best = mode.intervals.front();
  double best_d = 1e300;
  for (const Interval& i : mode.intervals) {
    const double d = std::abs(static_cast<double>(i.numerator) / i.denominator - want_s);
    if (d < best_d) best = i, best_d = d;
  }
  return best;
}

std::int64_t interval_ns(Interval i) {
  return static_cast<std::int64_t>(i.numerator) * 1'000'000'000 / static_cast<std::int64_t>(i.denominator);
}

}  // namespace cdpr::test::fake_uvc
