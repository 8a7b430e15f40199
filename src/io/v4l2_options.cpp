// capture: config -> V4l2Options (declared in v4l2_camera.hpp). Start-up code.
#include "cdpr/io/v4l2_camera.hpp"

namespace cdpr::io {

V4l2Options v4l2_options(const CaptureConfig& c) {
  V4l2Options o;
  o.device = c.device;
  o.width_px = c.width_px;
  o.height_px = c.height_px;
  o.fps = c.fps;
  o.pixel_formats = c.pixel_formats;
  for (const CameraControl& k : c.controls) o.controls.push_back({k.name, k.value});
  return o;
}

}  // namespace cdpr::io
