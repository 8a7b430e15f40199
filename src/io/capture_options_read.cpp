#include "cdpr/io/capture_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

const std::vector<std::string>& camera_control_names() {
  // Auto modes first: the camera takes a manual value only once its auto mode is off.
  static const std::vector<std::string> names{
      "focus_automatic_continuous", "auto_exposure", "white_balance_automatic", "exposure_dynamic_framerate",
      "focus_absolute", "exposure_time_absolute", "white_balance_temperature", "gain", "brightness",
      "power_line_frequency"};
  return names;
}

namespace {
void parse_controls(YamlMap& m, std::vector<CameraControl>& out) {
  out.clear();
  for (const std::string& name : camera_control_names()) {
    int value = 0;
    if (m.read(name, value, Range{-1'000'000, 1'000'000})) out.push_back({name, value});
  }
  m.finish();  // an unknown control name is an error here, not at the camera
}
}  // namespace

void parse_capture_section(YamlMap& m, CaptureConfig& out, const std::string& config_dir) {
  if (m.read("source", out.source)) {
    if (out.source != "sim" && out.source != "v4l2" && out.source != "files") {
      m.fail("source", "expected one of sim, v4l2, files; got '" + out.source + "'");
    }
  }
  if (m.read("device", out.device) && out.device.empty()) m.fail("device", "must not be empty");
  m.read("width_px", out.width_px, Range{16, 8192});
  m.read("height_px", out.height_px, Range{16, 8192});
  m.read("fps", out.fps, Range{1, 1000});
  if (m.read("pixel_formats", out.pixel_formats)) {
    if (out.pixel_formats.empty()) m.fail("pixel_formats", "at least one pixel format is needed");
    for (const auto& f : out.pixel_formats) {
      if (f != "mjpeg" && f != "yuyv") m.fail("pixel_formats", "expected mjpeg or yuyv, got '" + f + "'");
    }
  }
  m.read("buffers", out.buffers, Range{3, 64});
  if (auto files = m.map("files")) {
    if (files->read("path", out.files_path) && !out.files_path.empty() && out.files_path.front() != '/') {
      out.files_path = config_dir + "/" + out.files_path;
    }
    files->read("rate_hz", out.files_rate_hz, Range{0, 1000});
    files->read("loop", out.files_loop);
    files->finish();
  }
  if (auto reopen = m.map("reopen")) {
    reopen->read("initial_s", out.reopen_initial_s, Range{0.001, 3600});
    reopen->read("factor", out.reopen_factor, Range{1, 100});
    reopen->read("max_s", out.reopen_max_s, Range{0.001, 3600});
    reopen->finish();
    if (out.reopen_max_s < out.reopen_initial_s) {
      m.fail("reopen", "max_s must be at least initial_s");
    }
  }
  m.read("frame_timeout_s", out.frame_timeout_s, Range{0.01, 3600});
  m.read("decode_windows", out.decode_windows);
  if (auto controls = m.map("controls")) parse_controls(*controls, out.controls);
  m.finish();
  if (out.source == "files" && out.files_path.empty()) {
    m.fail("files", "source is 'files' but files.path is not set");
  }
}

}  // namespace cdpr
