#include "cdpr/runtime/image_tap.hpp"

#include <algorithm>
#include <cmath>

namespace cdpr::runtime {

namespace {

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

ImageCopy ImageCopy::sized(int max_width_px, int max_height_px) {
  ImageCopy c;
  // Every plane gets the luma plane's room (the chroma planes may be full size: 4:4:4), for
  // any frame up to the maximum: a copy is at most kMaxWidthPx wide and, when the frame is
  // that narrow (step 1), as high as the frame.
  c.stride = std::min(max_width_px, ImageTap::kMaxWidthPx);
  const std::size_t bytes = static_cast<std::size_t>(c.stride) * static_cast<std::size_t>(max_height_px);
  c.y.assign(bytes, 0);
  c.cb.assign(bytes, 128);
  c.cr.assign(bytes, 128);
  c.jpeg.assign(ImageTap::kMaxJpegBytes, 0);
  return c;
}

bool ImageCopy::copy_planes(const YCbCrView& v) {
  const int s = ImageTap::step_for(v.y.width);
  const int rows = static_cast<int>(y.size()) / std::max(stride, 1);
  if (v.y.empty() || (v.y.width + s - 1) / s > stride || (v.y.height + s - 1) / s > rows) return false;
  decimate(v.y, s, y.data(), stride, width_px, height_px);
  decimate(v.cb, s, cb.data(), stride, chroma_width_px, chroma_height_px);
  int w = 0, h = 0;
  decimate(v.cr, s, cr.data(), stride, w, h);
  frame_width_px = v.y.width;
  frame_height_px = v.y.height;
  step = s;
  is_jpeg = false;
  return true;
}

YCbCrView ImageCopy::view() const {
  return YCbCrView{PlaneView{y.data(), width_px, height_px, stride},
                   PlaneView{cb.data(), chroma_width_px, chroma_height_px, stride},
                   PlaneView{cr.data(), chroma_width_px, chroma_height_px, stride}};
}

ImageTap::ImageTap(double rate_hz, int max_width_px, int max_height_px)
    : copies_(ImageCopy::sized(max_width_px, max_height_px)),
      // A frame a little early still counts (camera frames do not come exactly on the rate's
      // grid): 5 Hz from 15 Hz is every third frame, not every fourth.
      period_ns_(static_cast<std::int64_t>(std::llround(0.9e9 / rate_hz))) {}

bool ImageTap::offer(const io::FrameBuffer& frame, std::int64_t now_ns) {
  if (copied_once_ && now_ns - last_copy_ns_ < period_ns_) return false;
  ImageCopy& c = copies_.write_slot();
  if (!frame.jpeg.empty()) {
    // Handed over as JPEG: the planes may hold only the tracking windows, the bytes the frame.
    if (frame.jpeg.size() > c.jpeg.size()) return false;
    std::copy(frame.jpeg.begin(), frame.jpeg.end(), c.jpeg.begin());
    c.jpeg_size = frame.jpeg.size();
    c.is_jpeg = true;
  } else if (!c.copy_planes(frame.view())) {
    return false;
  }
  c.capture_ns = frame.capture_ns;
  c.sequence = frame.sequence;
  copies_.publish();
  last_copy_ns_ = now_ns;
  copied_once_ = true;
  return true;
}

const ImageCopy* ImageTap::take() { return copies_.update() ? copies_.read().value : nullptr; }

}  // namespace cdpr::runtime
