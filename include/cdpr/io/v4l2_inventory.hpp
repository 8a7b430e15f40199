// What a V4L2 device offers, as `cdpr camera list` shows it: its identity (driver, card, bus),
// whether it captures video (a UVC webcam also has a metadata node that does not), every pixel
// format with its frame sizes and frame rates, and every control with its range, default and
// current value (the name `capture.controls` accepts beside the driver's label). Read-only: the
// device is opened without changing its format, so it works while another program streams.
// Threads: any (start-up and tools).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "cdpr/core/result.hpp"

namespace cdpr::io {

/// One frame size of a format and the rates it runs at (fastest first, as the driver lists
/// them). A stepwise or continuous range is given as its two ends with `range` set.
struct V4l2FrameSize {
  int width_px = 0;
  int height_px = 0;
  std::vector<double> fps;
  bool range = false;
};

struct V4l2FormatInfo {
  std::string fourcc;       ///< "MJPG", "YUYV"
  std::string description;  ///< the driver's text ("Motion-JPEG")
  bool compressed = false;
  std::vector<V4l2FrameSize> sizes;
};

struct V4l2ControlInfo {
  std::uint32_t id = 0;
  std::string name;   ///< the name `capture.controls` takes ("" if it takes none for this id)
  std::string label;  ///< the driver's label ("Focus, Automatic Continuous")
  std::string type;   ///< integer, boolean, menu, integer_menu, button, other
  std::int32_t minimum = 0, maximum = 0, step = 0, default_value = 0, value = 0;
  bool inactive = false;  ///< held by an auto mode right now (setting it may be refused)
  std::vector<std::pair<std::int32_t, std::string>> menu;  ///< menu entries the device offers
};

struct V4l2DeviceInfo {
  std::string path;
  std::string driver, card, bus_info;
  bool capture = false;  ///< a video capture node with streaming I/O (a camera cdpr can use)
  std::vector<V4l2FormatInfo> formats;
  std::vector<V4l2ControlInfo> controls;
};

/// Queries `path`. Errors name the device: missing, not a character device, not V4L2, busy.
Result<V4l2DeviceInfo> describe_v4l2_device(const std::string& path);

/// The video device nodes in `dir` (video0, video1, ... in numeric order), as full paths.
std::vector<std::string> v4l2_device_paths(const std::string& dir = "/dev");

}  // namespace cdpr::io
