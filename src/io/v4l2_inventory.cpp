// describe_v4l2_device and v4l2_device_paths (v4l2_inventory.hpp): QUERYCAP, ENUM_FMT /
// ENUM_FRAMESIZES / ENUM_FRAMEINTERVALS, and the control list by QUERYCTRL with
// V4L2_CTRL_FLAG_NEXT_CTRL (the way v4l2-ctl -l walks it), menus by QUERYMENU.
#include "cdpr/io/v4l2_inventory.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "cdpr/io/v4l2_camera.hpp"
#include "v4l2_ioctl.hpp"

namespace cdpr::io {

using detail::fourcc_text;
using detail::xioctl;

namespace {

std::string text(const std::uint8_t* s, std::size_t n) {
  return std::string(reinterpret_cast<const char*>(s), strnlen(reinterpret_cast<const char*>(s), n));
}

double fps_of(const v4l2_fract& interval) {
  return interval.numerator == 0 ? 0.0 : static_cast<double>(interval.denominator) / interval.numerator;
}

std::vector<double> rates(int fd, std::uint32_t fourcc, std::uint32_t w, std::uint32_t h, bool& range) {
  std::vector<double> out;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_frmivalenum e{};
    e.index = i;
    e.pixel_format = fourcc;
    e.width = w;
    e.height = h;
    if (xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &e) != 0) break;
    if (e.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
      out.push_back(fps_of(e.discrete));
      continue;
    }
    range = true;  // shortest interval = fastest rate first
    out.push_back(fps_of(e.stepwise.min));
    out.push_back(fps_of(e.stepwise.max));
    break;
  }
  return out;
}

std::vector<V4l2FrameSize> sizes(int fd, std::uint32_t fourcc) {
  std::vector<V4l2FrameSize> out;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_frmsizeenum s{};
    s.index = i;
    s.pixel_format = fourcc;
    if (xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &s) != 0) break;
    if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      V4l2FrameSize f{static_cast<int>(s.discrete.width), static_cast<int>(s.discrete.height), {}, false};
      f.fps = rates(fd, fourcc, s.discrete.width, s.discrete.height, f.range);
      out.push_back(std::move(f));
      continue;
    }
    // A range: its two ends, each with the rates it runs at.
    for (auto [w, h] : {std::pair{s.stepwise.min_width, s.stepwise.min_height},
                        std::pair{s.stepwise.max_width, s.stepwise.max_height}}) {
      V4l2FrameSize f{static_cast<int>(w), static_cast<int>(h), {}, true};
      bool ignored = false;
      f.fps = rates(fd, fourcc, w, h, ignored);
      out.push_back(std::move(f));
    }
    break;
  }
  return out;
}

std::vector<V4l2FormatInfo> formats(int fd) {
  std::vector<V4l2FormatInfo> out;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd, VIDIOC_ENUM_FMT, &d) != 0) break;
    out.push_back({fourcc_text(d.pixelformat), text(d.description, sizeof d.description),
                   (d.flags & V4L2_FMT_FLAG_COMPRESSED) != 0, sizes(fd, d.pixelformat)});
  }
  return out;
}

const char* type_name(std::uint32_t type) {
  switch (type) {
    case V4L2_CTRL_TYPE_INTEGER: return "integer";
    case V4L2_CTRL_TYPE_BOOLEAN: return "boolean";
    case V4L2_CTRL_TYPE_MENU: return "menu";
    case V4L2_CTRL_TYPE_INTEGER_MENU: return "integer_menu";
    case V4L2_CTRL_TYPE_BUTTON: return "button";
    default: return "other";
  }
}

V4l2ControlInfo control_info(int fd, const v4l2_queryctrl& q) {
  V4l2ControlInfo c;
  c.id = q.id;
  c.name = v4l2_control_name(q.id);
  c.label = text(q.name, sizeof q.name);
  c.type = type_name(q.type);
  c.minimum = q.minimum;
  c.maximum = q.maximum;
  c.step = q.step;
  c.default_value = q.default_value;
  c.inactive = (q.flags & V4L2_CTRL_FLAG_INACTIVE) != 0;
  v4l2_control value{q.id, 0};
  if (xioctl(fd, VIDIOC_G_CTRL, &value) == 0) c.value = value.value;
  if (q.type == V4L2_CTRL_TYPE_MENU || q.type == V4L2_CTRL_TYPE_INTEGER_MENU) {
    for (std::int32_t i = std::max(q.minimum, 0); i <= q.maximum && i < 256; ++i) {
      v4l2_querymenu m{};
      m.id = q.id;
      m.index = static_cast<std::uint32_t>(i);
      if (xioctl(fd, VIDIOC_QUERYMENU, &m) != 0) continue;  // an entry the camera lacks
      c.menu.emplace_back(i, q.type == V4L2_CTRL_TYPE_MENU ? text(m.name, sizeof m.name) : std::to_string(m.value));
    }
  }
  return c;
}

std::vector<V4l2ControlInfo> controls(int fd) {
  std::vector<V4l2ControlInfo> out;
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  // Bounded: a driver that kept answering with the same id would otherwise loop forever.
  for (int n = 0; n < 1024 && xioctl(fd, VIDIOC_QUERYCTRL, &q) == 0; ++n) {
    if (!(q.flags & V4L2_CTRL_FLAG_DISABLED) && q.type != V4L2_CTRL_TYPE_CTRL_CLASS) out.push_back(control_info(fd, q));
    const std::uint32_t last = q.id;
    q = {};
    q.id = last | V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return out;
}

// Closes the descriptor on every return path.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Result<V4l2DeviceInfo> describe_v4l2_device(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return fail(path + ": " + std::strerror(errno));
  if (!S_ISCHR(st.st_mode)) return fail(path + ": not a device");
  const Fd f{::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) return fail(path + ": " + std::strerror(errno));
  v4l2_capability cap{};
  if (xioctl(f.fd, VIDIOC_QUERYCAP, &cap) != 0) return fail(path + ": not a V4L2 device (VIDIOC_QUERYCAP: " + std::strerror(errno) + ")");
  V4l2DeviceInfo info;
  info.path = path;
  info.driver = text(cap.driver, sizeof cap.driver);
  info.card = text(cap.card, sizeof cap.card);
  info.bus_info = text(cap.bus_info, sizeof cap.bus_info);
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  info.capture = (caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING);
  if (caps & V4L2_CAP_VIDEO_CAPTURE) info.formats = formats(f.fd);
  info.controls = controls(f.fd);
  return info;
}

std::vector<std::string> v4l2_device_paths(const std::string& dir) {
  std::vector<std::pair<long, std::string>> found;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("video", 0) != 0 || name.size() == 5) continue;
    const std::string digits = name.substr(5);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }) || digits.size() > 6) continue;
    found.emplace_back(std::stol(digits), e.path().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& [n, p] : found) out.push_back(std::move(p));
  return out;
}

}  // namespace cdpr::io
