// The emulated camera's controls: a C920's set (ranges and defaults as it reports them), with
// uvcvideo's rules: values clamped to the range and rounded to the step, menu entries the camera
// lacks refused, a manual control inactive while its auto mode is on (setting it then fails
// with cfg_.inactive_set_errno, or is ignored when that is 0), a missing control EINVAL.
// Threads: any; mu_ held.
#include <algorithm>
#include <cerrno>
#include <cstring>

#include "fake_uvc_device.hpp"

namespace cdpr::test::fake_uvc {

namespace {
int error(int e) {
  errno = e;
  return -1;
}

v4l2_queryctrl info(std::uint32_t id, v4l2_ctrl_type type, const char* name, int min, int max, int step, int def) {
  v4l2_queryctrl q{};
  q.id = id;
  q.type = type;
  std::strncpy(reinterpret_cast<char*>(q.name), name, sizeof q.name - 1);
  q.minimum = min;
  q.maximum = max;
  q.step = step;
  q.default_value = def;
  return q;
}

/// The auto control that makes `id` inactive, and whether its current value does.
bool inactive(std::uint32_t id, const std::vector<Control>& all) {
  auto value_of = [&](std::uint32_t cid) {
    for (const Control& c : all) {
      if (c.info.id == cid) return c.value;
    }
    return 0;
  };
  switch (id) {
    case V4L2_CID_FOCUS_ABSOLUTE: return value_of(V4L2_CID_FOCUS_AUTO) != 0;
    case V4L2_CID_WHITE_BALANCE_TEMPERATURE: return value_of(V4L2_CID_AUTO_WHITE_BALANCE) != 0;
    case V4L2_CID_EXPOSURE_ABSOLUTE: {
      const int mode = value_of(V4L2_CID_EXPOSURE_AUTO);
      return mode != V4L2_EXPOSURE_MANUAL && mode != V4L2_EXPOSURE_SHUTTER_PRIORITY;
    }
    default: return false;
  }
}

const char* menu_name(std::uint32_t id, std::uint32_t index) {
  if (id == V4L2_CID_EXPOSURE_AUTO) {
    // A C920 offers manual and aperture priority only.
    if (index == V4L2_EXPOSURE_MANUAL) return "Manual Mode";
    if (index == V4L2_EXPOSURE_APERTURE_PRIORITY) return "Aperture Priority Mode";
  }
  if (id == V4L2_CID_POWER_LINE_FREQUENCY && index <= 2) {
    static const char* names[] = {"Disabled", "50 Hz", "60 Hz"};
    return names[index];
  }
  return nullptr;
}
}  // namespace

void Device::init_controls() {
  const std::vector<v4l2_queryctrl> c920{
      info(V4L2_CID_BRIGHTNESS, V4L2_CTRL_TYPE_INTEGER, "Brightness", 0, 255, 1, 128),
      info(V4L2_CID_AUTO_WHITE_BALANCE, V4L2_CTRL_TYPE_BOOLEAN, "White Balance, Automatic", 0, 1, 1, 1),
      info(V4L2_CID_GAIN, V4L2_CTRL_TYPE_INTEGER, "Gain", 0, 255, 1, 0),
      info(V4L2_CID_POWER_LINE_FREQUENCY, V4L2_CTRL_TYPE_MENU, "Power Line Frequency", 0, 2, 1, 2),
      info(V4L2_CID_WHITE_BALANCE_TEMPERATURE, V4L2_CTRL_TYPE_INTEGER, "White Balance Temperature", 2000, 6500, 1, 4000),
      info(V4L2_CID_EXPOSURE_AUTO, V4L2_CTRL_TYPE_MENU, "Auto Exposure", 0, 3, 1, V4L2_EXPOSURE_APERTURE_PRIORITY),
      info(V4L2_CID_EXPOSURE_ABSOLUTE, V4L2_CTRL_TYPE_INTEGER, "Exposure Time, Absolute", 3, 2047, 1, 250),
      info(V4L2_CID_EXPOSURE_AUTO_PRIORITY, V4L2_CTRL_TYPE_BOOLEAN, "Exposure, Dynamic Framerate", 0, 1, 1, 0),
      info(V4L2_CID_FOCUS_ABSOLUTE, V4L2_CTRL_TYPE_INTEGER, "Focus, Absolute", 0, 250, 5, 0),
      info(V4L2_CID_FOCUS_AUTO, V4L2_CTRL_TYPE_BOOLEAN, "Focus, Automatic Continuous", 0, 1, 1, 1),
  };
  for (const v4l2_queryctrl& q : c920) {
    if (std::find(cfg_.missing_controls.begin(), cfg_.missing_controls.end(), q.id) != cfg_.missing_controls.end()) continue;
    controls_.push_back({q, q.default_value});
  }
  std::sort(controls_.begin(), controls_.end(), [](const Control& a, const Control& b) { return a.info.id < b.info.id; });
}

Control* Device::find_control_locked(std::uint32_t id) {
  for (Control& c : controls_) {
    if (c.info.id == id) return &c;
  }
  return nullptr;
}

std::int32_t Device::control(std::uint32_t id) const {
  std::lock_guard lock(mu_);
  for (const Control& c : controls_) {
    if (c.info.id == id) return c.value;
  }
  return -1;
}

int Device::set_control_locked(std::uint32_t id, std::int32_t value) {
  Control* c = find_control_locked(id);
  if (c == nullptr) return error(EINVAL);
  const v4l2_queryctrl& q = c->info;
  if (q.type == V4L2_CTRL_TYPE_MENU) {
    if (value < q.minimum || value > q.maximum || menu_name(id, static_cast<std::uint32_t>(value)) == nullptr) {
      return error(EINVAL);
    }
  } else {
    value = std::clamp(value, q.minimum, q.maximum);
    value = q.minimum + (value - q.minimum + q.step / 2) / q.step * q.step;
  }
  if (inactive(id, controls_)) {
    if (cfg_.inactive_set_errno != 0) return error(cfg_.inactive_set_errno);
    return 0;  // accepted and ignored: the auto mode keeps control
  }
  c->value = value;
  return 0;
}

int Device::control_ioctl_locked(unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_QUERYCTRL: {
      auto* q = static_cast<v4l2_queryctrl*>(arg);
      const bool next = (q->id & V4L2_CTRL_FLAG_NEXT_CTRL) != 0;
      const std::uint32_t id = q->id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND);
      for (const Control& c : controls_) {
        if (next ? c.info.id > id : c.info.id == id) {
          *q = c.info;
          if (inactive(c.info.id, controls_)) q->flags |= V4L2_CTRL_FLAG_INACTIVE;
          return 0;
        }
      }
      return error(EINVAL);
    }
    case VIDIOC_QUERYMENU: {
      auto* m = static_cast<v4l2_querymenu*>(arg);
      const char* name = find_control_locked(m->id) ? menu_name(m->id, m->index) : nullptr;
      if (name == nullptr) return error(EINVAL);
      std::memset(m->name, 0, sizeof m->name);
      std::strncpy(reinterpret_cast<char*>(m->name), name, sizeof m->name - 1);
      return 0;
    }
    case VIDIOC_G_CTRL: {
      auto* c = static_cast<v4l2_control*>(arg);
      const Control* found = find_control_locked(c->id);
      if (found == nullptr) return error(EINVAL);
      c->value = found->value;
      return 0;
    }
    case VIDIOC_S_CTRL: {
      auto* c = static_cast<v4l2_control*>(arg);
      if (set_control_locked(c->id, c->value) != 0) return -1;
      c->value = find_control_locked(c->id)->value;
      return 0;
    }
    default: return ext_controls_locked(static_cast<v4l2_ext_controls*>(arg), request);
  }
}

int Device::ext_controls_locked(v4l2_ext_controls* c, unsigned long request) {
  // Validate first: a missing control fails the whole call (error_idx = count for S_EXT_CTRLS:
  // nothing was applied), as v4l2-ctrls does.
  for (std::uint32_t i = 0; i < c->count; ++i) {
    if (find_control_locked(c->controls[i].id) == nullptr) {
      c->error_idx = request == VIDIOC_S_EXT_CTRLS ? c->count : i;
      return error(EINVAL);
    }
  }
  for (std::uint32_t i = 0; i < c->count; ++i) {
    v4l2_ext_control& e = c->controls[i];
    if (request == VIDIOC_S_EXT_CTRLS && set_control_locked(e.id, e.value) != 0) {
      c->error_idx = i;
      return -1;
    }
    if (request != VIDIOC_TRY_EXT_CTRLS) e.value = find_control_locked(e.id)->value;
  }
  return 0;
}

}  // namespace cdpr::test::fake_uvc
