// `cdpr camera list` and `cdpr camera grab`: camera bring-up. `list` shows every V4L2 device
// (or the ones named) with its formats, frame sizes, frame rates and controls (the names
// `capture.controls` takes), as JSON Lines or, with --text, as a table to read. `grab` opens a
// camera exactly as the daemon does (the same V4l2Camera, formats in preference order, the
// controls of `capture.controls` or --control set and read back), lets the camera settle for
// --skip frames, and writes one frame for `cdpr detect`: the camera's own JPEG bytes for MJPEG
// (the standard Huffman tables added when the camera left them out; nothing re-encoded), or
// the daemon's planes at JPEG quality 100 for YUYV.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/jpeg_write.hpp"
#include "cdpr/io/v4l2_camera.hpp"
#include "cdpr/io/v4l2_inventory.hpp"

namespace cdpr::cli {

namespace {

nlohmann::json to_json(const io::V4l2DeviceInfo& d) {
  nlohmann::json formats = nlohmann::json::array();
  for (const auto& f : d.formats) {
    nlohmann::json sizes = nlohmann::json::array();
    for (const auto& s : f.sizes) {
      sizes.push_back({{"width_px", s.width_px}, {"height_px", s.height_px}, {"fps", s.fps}, {"range", s.range}});
    }
    formats.push_back({{"fourcc", f.fourcc}, {"description", f.description}, {"compressed", f.compressed}, {"sizes", sizes}});
  }
  nlohmann::json controls = nlohmann::json::array();
  for (const auto& c : d.controls) {
    nlohmann::json menu = nlohmann::json::array();
    for (const auto& [index, name] : c.menu) menu.push_back({{"value", index}, {"name", name}});
    controls.push_back({{"name", c.name.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.name)},
                        {"label", c.label}, {"type", c.type}, {"min", c.minimum}, {"max", c.maximum},
                        {"step", c.step}, {"default", c.default_value}, {"value", c.value},
                        {"inactive", c.inactive}, {"menu", menu}});
  }
  return {{"device", d.path}, {"driver", d.driver}, {"card", d.card}, {"bus", d.bus_info},
          {"capture", d.capture}, {"formats", formats}, {"controls", controls}};
}

std::string rates_text(const io::V4l2FrameSize& s) {
  std::string out;
  for (std::size_t i = 0; i < s.fps.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s%.4g", i == 0 ? "" : (s.range ? "-" : " "), s.fps[i]);
    out += buf;
  }
  return out + " fps";
}

void print_text(const io::V4l2DeviceInfo& d) {
  std::cout << d.path << ": " << d.card << " (" << d.driver << ", " << d.bus_info << ")"
            << (d.capture ? "" : " -- not a video capture device (a UVC camera's metadata node?)") << "\n";
  for (const auto& f : d.formats) {
    std::cout << "  " << f.fourcc << " (" << f.description << ")\n";
    for (const auto& s : f.sizes) {
      std::cout << "    " << s.width_px << "x" << s.height_px << (s.range ? " (range end)" : "") << ": " << rates_text(s) << "\n";
    }
  }
  if (!d.controls.empty()) std::cout << "  controls (capture.controls name: range, default, now):\n";
  for (const auto& c : d.controls) {
    std::cout << "    " << (c.name.empty() ? "(" + c.label + ")" : c.name) << ": " << c.type << " " << c.minimum << ".."
              << c.maximum << " step " << c.step << ", default " << c.default_value << ", now " << c.value
              << (c.inactive ? " (inactive: an auto mode holds it)" : "");
    for (const auto& [index, name] : c.menu) std::cout << (index == c.menu.front().first ? " [" : ", ") << index << "=" << name;
    std::cout << (c.menu.empty() ? "" : "]") << "\n";
  }
}

struct ListArgs {
  std::vector<std::string> devices;
  std::string dir = "/dev";
  bool text = false;
};

void run_list(const ListArgs& a, Context& ctx) {
  const std::vector<std::string> paths = a.devices.empty() ? io::v4l2_device_paths(a.dir) : a.devices;
  if (paths.empty()) {
    std::cerr << "cdpr camera list: no video devices in " << a.dir << " (is the camera plugged in? ls " << a.dir << "/video*)\n";
    ctx.exit_code = 1;
    return;
  }
  int failed = 0;
  for (const std::string& p : paths) {
    const auto info = io::describe_v4l2_device(p);
    if (!info) {
      std::cerr << "cdpr camera list: " << one_line(info.error().message) << "\n";
      ++failed;
      continue;
    }
    if (a.text) {
      print_text(*info);
    } else {
      print_json(to_json(*info));
    }
  }
  ctx.exit_code = failed == 0 ? 0 : 1;
}

struct GrabArgs {
  std::string config;
  std::string device;
  std::string out;
  std::string format;
  int width_px = 0, height_px = 0;
  double fps = 0;
  int skip = 10;
  double timeout_s = 5.0;
  std::vector<std::string> controls;
};

io::V4l2Control parse_control(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError("--control " + s + ": expected NAME=VALUE");
  const std::string name = s.substr(0, eq), value = s.substr(eq + 1);
  if (io::v4l2_control_id(name) == 0) throw UsageError("--control " + s + ": unknown camera control '" + name + "'");
  try {
    std::size_t used = 0;
    const long v = std::stol(value, &used);
    if (used != value.size() || v < INT32_MIN || v > INT32_MAX) throw std::invalid_argument(value);
    return {name, static_cast<std::int32_t>(v)};
  } catch (const std::logic_error&) {
    throw UsageError("--control " + s + ": the value must be an integer");
  }
}

bool ends_with_jpeg(const std::string& path) {
  auto ends = [&](const char* ext) {
    const std::string e = ext;
    if (path.size() < e.size()) return false;
    std::string tail = path.substr(path.size() - e.size());
    for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == e;
  };
  return ends(".jpg") || ends(".jpeg");
}

// The camera as the daemon would open it: capture: of --config, then the flags on top.
io::V4l2Options grab_options(const GrabArgs& a) {
  io::V4l2Options o;
  if (!a.config.empty()) o = io::v4l2_options(load_config(a.config).capture);
  if (!a.device.empty()) o.device = a.device;
  if (a.width_px > 0) o.width_px = a.width_px;
  if (a.height_px > 0) o.height_px = a.height_px;
  if (a.fps > 0) o.fps = a.fps;
  if (!a.format.empty()) o.pixel_formats = {a.format};
  for (const std::string& c : a.controls) o.controls.push_back(parse_control(c));
  return o;
}

nlohmann::json control_json(const io::V4l2Camera& cam) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : cam.controls()) {
    out.push_back({{"name", c.name}, {"wanted", c.wanted}, {"held", c.held},
                   {"note", c.note.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.note)}});
  }
  return out;
}

/// Grabs skip + 1 good frames (a corrupt one is retried, up to 3 in a row); the last one stays
/// in `frame` (and, for MJPEG, its bytes where copy_compressed_to points).
Result<void> grab_settled(io::V4l2Camera& cam, const GrabArgs& a, io::FrameBuffer& frame) {
  int bad_in_row = 0;
  for (int good = 0; good <= a.skip;) {
    const auto r = cam.grab(frame, a.timeout_s);
    if (r && *r == io::GrabStatus::frame) {
      ++good;
      bad_in_row = 0;
      continue;
    }
    if (r) {
      char buf[64];
      std::snprintf(buf, sizeof buf, ": no frame within %g s", a.timeout_s);
      return fail(cam.describe() + buf);
    }
    if (!cam.last_error_was_frame() || ++bad_in_row >= 3) return std::unexpected(r.error());
  }
  return {};
}

void run_grab(const GrabArgs& a, Context& ctx) {
  if (!ends_with_jpeg(a.out)) throw UsageError("--out " + a.out + ": the frame is written as a JPEG; name it .jpg or .jpeg");
  if (a.skip < 0 || a.skip > 1000) throw UsageError("--skip must be in [0, 1000]");
  if (!(a.timeout_s > 0 && a.timeout_s <= 600)) throw UsageError("--timeout-s must be in (0, 600]");
  const io::V4l2Options o = grab_options(a);
  auto cam = io::V4l2Camera::open(o);
  if (!cam) {
    std::cerr << "cdpr camera grab: " << one_line(cam.error().message) << "\n";
    ctx.exit_code = 1;
    return;
  }
  std::vector<std::uint8_t> camera_jpeg;
  (*cam)->copy_compressed_to(&camera_jpeg);
  io::FrameBuffer frame((*cam)->width_px(), (*cam)->height_px());
  const bool mjpeg = (*cam)->pixel_format() == "MJPG";
  Result<std::vector<std::uint8_t>> bytes = fail("");
  if (auto got = grab_settled(**cam, a, frame); !got) {
    bytes = std::unexpected(got.error());
  } else {
    bytes = mjpeg ? io::with_huffman_tables(camera_jpeg) : io::encode_jpeg_planes(frame.view(), 100);
  }
  Result<void> written = bytes ? write_file_atomically(a.out, std::string(bytes->begin(), bytes->end()))
                               : Result<void>(std::unexpected(bytes.error()));
  if (!written) {
    std::cerr << "cdpr camera grab: " << one_line(written.error().message) << "\n";
    ctx.exit_code = 1;
    return;
  }
  print_json({{"device", o.device}, {"camera", (*cam)->describe()}, {"format", (*cam)->pixel_format()},
              {"width_px", (*cam)->width_px()}, {"height_px", (*cam)->height_px()}, {"fps", (*cam)->fps()},
              {"frames_skipped", a.skip}, {"sequence", frame.sequence}, {"frames_lost", (*cam)->frames_lost()},
              {"out", a.out}, {"bytes", bytes->size()},
              {"written", mjpeg ? (io::jpeg_has_huffman_tables(camera_jpeg) ? "the camera's JPEG"
                                                                              : "the camera's JPEG, standard Huffman tables added")
                                : "the YUYV frame's planes, JPEG quality 100"},
              {"controls", control_json(**cam)}});
  ctx.exit_code = 0;
}

}  // namespace

void add_camera_command(CLI::App& app, Context& ctx) {
  CLI::App* camera = app.add_subcommand("camera", "Camera bring-up: list V4L2 cameras, grab a frame");
  camera->require_subcommand(1);

  auto l = std::make_shared<ListArgs>();
  CLI::App* list = camera->add_subcommand("list", "V4L2 devices with their formats, sizes, frame rates and controls");
  list->add_option("--device", l->devices, "device to describe (repeatable; default: every /dev/video*)");
  list->add_option("--dir", l->dir, "where to look for video devices")->capture_default_str();
  list->add_flag("--text", l->text, "a table to read instead of JSON Lines");
  list->callback([l, &ctx] { run_list(*l, ctx); });

  auto g = std::make_shared<GrabArgs>();
  CLI::App* grab = camera->add_subcommand("grab", "One frame from a camera, opened as the daemon opens it, as a JPEG file");
  grab->add_option("--out", g->out, "output JPEG (.jpg)")->required();
  grab->add_option("--config", g->config, "take the camera settings (capture:) from this daemon config");
  grab->add_option("--device", g->device, "camera device (default: capture.device, else /dev/video0)");
  grab->add_option("--width", g->width_px, "frame width, px (default 1920 or capture.width_px)");
  grab->add_option("--height", g->height_px, "frame height, px (default 1080 or capture.height_px)");
  grab->add_option("--fps", g->fps, "frame rate, Hz (default 30 or capture.fps)");
  grab->add_option("--format", g->format, "pixel format (default: mjpeg, else yuyv)")->check(CLI::IsMember({"mjpeg", "yuyv"}));
  grab->add_option("--control", g->controls, "camera control NAME=VALUE, set before grabbing (repeatable)");
  grab->add_option("--skip", g->skip, "frames to let pass first (auto exposure settling)")->capture_default_str();
  grab->add_option("--timeout-s", g->timeout_s, "longest wait for one frame, s")->capture_default_str();
  grab->callback([g, &ctx] { run_grab(*g, ctx); });
}

}  // namespace cdpr::cli
