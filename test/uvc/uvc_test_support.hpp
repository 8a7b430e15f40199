// Shared pieces of the emulated-camera tests: a camera config serving synthetic JPEG scenes,
// and opening the real V4l2Camera on it.
#pragma once

#include <linux/videodev2.h>
#include <turbojpeg.h>

#include <memory>
#include <vector>

#include "cdpr/io/v4l2_camera.hpp"
#include "fake_uvc/fake_uvc.hpp"
#include "io/frame_test_support.hpp"

namespace cdpr::test {

/// `count` distinct 4:2:0 JPEG scenes of w x h (as a C920 encodes MJPEG), with their DHT.
inline std::vector<std::vector<std::uint8_t>> scenes(int w, int h, int count, int quality = 90) {
  std::vector<std::vector<std::uint8_t>> out;
  for (int i = 0; i < count; ++i) out.push_back(encode_jpeg(synthetic_scene(w, h, i), TJSAMP_420, quality));
  return out;
}

/// The planes a camera delivered into `buf` (visible part only), for comparison.
inline std::vector<std::uint8_t> planes(const io::FrameBuffer& buf) {
  const YCbCrView v = buf.view();
  std::vector<std::uint8_t> out;
  for (const PlaneView* p : {&v.y, &v.cb, &v.cr}) {
    for (int y = 0; y < p->height; ++y) out.insert(out.end(), p->row(y), p->row(y) + p->width);
  }
  return out;
}

inline fake_uvc::Config camera_serving(int w, int h, int count = 2) {
  fake_uvc::Config c;
  c.frames = fake_uvc::jpeg_frames(scenes(w, h, count));
  return c;
}

inline io::V4l2Options options(int w, int h, double fps, std::vector<std::string> formats = {"mjpeg", "yuyv"}) {
  io::V4l2Options o;
  o.device = fake_uvc::Config{}.path;
  o.width_px = w;
  o.height_px = h;
  o.fps = fps;
  o.pixel_formats = std::move(formats);
  return o;
}

inline std::unique_ptr<io::V4l2Camera> open_camera(const io::V4l2Options& o) {
  auto cam = io::V4l2Camera::open(o);
  if (!cam) return nullptr;
  return std::move(*cam);
}

}  // namespace cdpr::test
