// V4l2Camera's camera controls (declared in v4l2_camera.hpp): set at open, auto modes first,
// each read back. A control the camera lacks (EINVAL), refuses (EBUSY/EACCES while an auto
// mode still holds it) or silently ignores is reported in controls(), not an open failure: the
// camera still gives frames, and the report says what it holds.
// Threads: the capture thread (open).
#include <linux/videodev2.h>
#include <sys/ioctl.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "cdpr/io/v4l2_camera.hpp"
#include "v4l2_ioctl.hpp"

namespace cdpr::io {

namespace {

struct Known {
  const char* name;
  std::uint32_t id;
  bool auto_mode;  // gates other controls: set first
};

// The names of the current kernel (v4l2-ctl -l); a C920's set.
constexpr Known kControls[] = {
    {"focus_automatic_continuous", V4L2_CID_FOCUS_AUTO, true},
    {"auto_exposure", V4L2_CID_EXPOSURE_AUTO, true},
    {"white_balance_automatic", V4L2_CID_AUTO_WHITE_BALANCE, true},
    {"exposure_dynamic_framerate", V4L2_CID_EXPOSURE_AUTO_PRIORITY, true},
    {"focus_absolute", V4L2_CID_FOCUS_ABSOLUTE, false},
    {"exposure_time_absolute", V4L2_CID_EXPOSURE_ABSOLUTE, false},
    {"white_balance_temperature", V4L2_CID_WHITE_BALANCE_TEMPERATURE, false},
    {"gain", V4L2_CID_GAIN, false},
    {"brightness", V4L2_CID_BRIGHTNESS, false},
    {"power_line_frequency", V4L2_CID_POWER_LINE_FREQUENCY, false},
};

const Known* find(const std::string& name) {
  for (const Known& k : kControls) {
    if (name == k.name) return &k;
  }
  return nullptr;
}

}  // namespace

using detail::xioctl;

std::uint32_t v4l2_control_id(const std::string& name) {
  const Known* k = find(name);
  return k ? k->id : 0;
}

std::string v4l2_control_name(std::uint32_t id) {
  for (const Known& k : kControls) {
    if (k.id == id) return k.name;
  }
  return "";
}

Result<void> V4l2Camera::apply_controls(const std::vector<V4l2Control>& wanted) {
  std::vector<V4l2Control> order = wanted;
  for (const V4l2Control& c : order) {
    if (!find(c.name)) return fail(device_ + ": unknown camera control '" + c.name + "'");
  }
  // Auto modes first: a manual value (focus_absolute) is refused while its auto mode is on.
  std::stable_partition(order.begin(), order.end(), [](const V4l2Control& c) { return find(c.name)->auto_mode; });
  controls_.clear();
  for (const V4l2Control& c : order) {
    V4l2ControlResult r{c.name, c.value, 0, ""};
    v4l2_control ctl{find(c.name)->id, c.value};
    if (xioctl(fd_, VIDIOC_S_CTRL, &ctl) != 0) {
      r.note = errno == EINVAL ? "not supported by this camera" : std::string("refused: ") + std::strerror(errno);
    }
    v4l2_control got{find(c.name)->id, 0};
    if (xioctl(fd_, VIDIOC_G_CTRL, &got) == 0) {
      r.held = got.value;
      // Drivers clamp and round to the control's step, or ignore a value an auto mode holds.
      if (r.note.empty() && got.value != c.value) r.note = "camera holds " + std::to_string(got.value);
    } else if (r.note.empty()) {
      r.note = std::string("cannot be read back: ") + std::strerror(errno);
    }
    controls_.push_back(std::move(r));
  }
  return {};
}

std::string V4l2Camera::control_problems() const {
  std::string out;
  for (const V4l2ControlResult& r : controls_) {
    if (r.note.empty()) continue;
    if (!out.empty()) out += "; ";
    out += r.name + "=" + std::to_string(r.wanted) + ": " + r.note;
  }
  return out;
}

}  // namespace cdpr::io
