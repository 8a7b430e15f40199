// The `capture:` config section (the daemon's camera / frame source). Start-up code only.
#pragma once

#include <string>
#include <vector>

namespace cdpr {

class YamlMap;

/// A camera control set at open (capture.controls: name: value), by its V4L2 name.
struct CameraControl {
  std::string name;
  int value = 0;
};

/// The names capture.controls accepts (those of `v4l2-ctl -l`; a C920 has them all).
const std::vector<std::string>& camera_control_names();

struct CaptureConfig {
  /// sim | v4l2 | files
  std::string source = "sim";
  std::string device = "/dev/video0";
  int width_px = 1920;
  int height_px = 1080;
  double fps = 30.0;
  /// V4L2 pixel formats in order of preference (mjpeg, yuyv).
  std::vector<std::string> pixel_formats{"mjpeg", "yuyv"};
  /// Frames in flight between capture and vision (pool size), [3, 64].
  int buffers = 6;
  /// files source: a directory (its *.jpg, *.jpeg, *.png in name order) or one image file.
  std::string files_path;
  /// files source: replay rate, Hz; 0 = as fast as the consumer takes them.
  double files_rate_hz = 30.0;
  bool files_loop = true;
  /// Reopening a camera that failed: first delay, growth factor per failure, largest delay.
  double reopen_initial_s = 0.5;
  double reopen_factor = 2.0;
  double reopen_max_s = 10.0;
  /// A camera silent this long is treated as failed and reopened, s.
  double frame_timeout_s = 2.0;
  /// MJPEG frames in tracking: decode only the MCUs under the landmarks' search windows (the
  /// whole frame when a landmark is lost); false decodes every frame whole.
  bool decode_windows = true;
  /// v4l2 source: controls set at every open (focus, exposure, white balance), in the order of
  /// camera_control_names(); empty = the camera's own settings.
  std::vector<CameraControl> controls;
};

/// Relative files paths are resolved against `config_dir`.
void parse_capture_section(YamlMap& m, CaptureConfig& out, const std::string& config_dir);

}  // namespace cdpr
