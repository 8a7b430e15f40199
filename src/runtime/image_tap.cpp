#include "cdpr/runtime/image_tap.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::runtime {

namespace {

ImageCopy sized_copy(int max_width_px, int max_height_px) {
  ImageCopy c;
  // Every plane gets the luma plane's room (the chroma planes may be full size: 4:4:4), for
  // any frame up to the maximum: a copy is at most kMaxWidthPx wide and, when the frame is
  // that narrow (step 1), as high as the frame.
  c.stride = std::min(max_width_px, ImageTap::kMaxWidthPx);
  const std::size_t bytes = static_cast<std::size_t>(c.stride) * static_cast<std::size_t>(max_height_px);
  c.y.assign(bytes, 0);
  c.cb.assign(bytes, 128);
  c.cr.assign(bytes, 128);
  return c;
}

// Every step-th sample of every step-th row of `in` into `out` (rows `stride` apart); the
// output size (ceil(n / step)) is what it returns.
void decimate(const PlaneView& in, int step, std::uint8_t* out, int stride, int& w, int& h) {
  w = (in.width + step - 1) / step;
  h = (in.height + step - 1) / step;
  for (int j = 0; j < h; ++j) {
    const std::uint8_t* src = in.row(j * step);
    std::uint8_t* dst = out + static_cast<std::ptrdiff_t>(j) * stride;
    for (int i = 0; i < w; ++i) dst[i] = src[i * step];
  }
}

}  // namespace

YCbCrView ImageCopy::view() const {
  return YCbCrView{PlaneView{y.data(), width_px, height_px, stride},
                   PlaneView{cb.data(), chroma_width_px, chroma_height_px, stride},
                   PlaneView{cr.data(), chroma_width_px, chroma_height_px, stride}};
}

ImageTap::ImageTap(double rate_hz, int max_width_px, int max_height_px)
    : copies_(sized_copy(max_width_px, max_height_px)),
      // A frame a little early still counts (camera frames do not come exactly on the rate's
      // grid): 5 Hz from 15 Hz is every third frame, not every fourth.
      period_ns_(static_cast<std::int64_t>(std::llround(0.9e9 / rate_hz))) {}

bool ImageTap::offer(const io::FrameBuffer& frame, std::int64_t now_ns) {
  if (copied_once_ && now_ns - last_copy_ns_ < period_ns_) return false;
  const YCbCrView v = frame.view();
  const int step = step_for(v.y.width);
  ImageCopy& c = copies_.write_slot();
  const int rows = static_cast<int>(c.y.size()) / std::max(c.stride, 1);
  if (v.y.empty() || (v.y.width + step - 1) / step > c.stride || (v.y.height + step - 1) / step > rows) return false;
  decimate(v.y, step, c.y.data(), c.stride, c.width_px, c.height_px);
  decimate(v.cb, step, c.cb.data(), c.stride, c.chroma_width_px, c.chroma_height_px);
  int w = 0, h = 0;
  decimate(v.cr, step, c.cr.data(), c.stride, w, h);
  c.frame_width_px = v.y.width;
  c.frame_height_px = v.y.height;
  c.step = step;
  c.capture_ns = frame.capture_ns;
  c.sequence = frame.sequence;
  copies_.publish();
  last_copy_ns_ = now_ns;
  copied_once_ = true;
  return true;
}

const ImageCopy* ImageTap::take() { return copies_.update() ? copies_.read().value : nullptr; }

}  // namespace cdpr::runtime
