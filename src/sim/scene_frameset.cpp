// The definition of data/frames/: one SceneSpec per category and frame, and the truth/config text.
#include "cdpr/sim/scene_frameset.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "cdpr/sim/random_scene.hpp"
#include "render_layers.hpp"

namespace cdpr::sim {

namespace {

// The lens of the distortion category: a C920-like barrel distortion (about 57 px at the image
// corners, 15 px at the upper pulleys), principal point off centre.
CameraIntrinsics distorted_lens() {
  CameraIntrinsics k;
  k.fx_px = 1452.7;
  k.fy_px = 1449.3;
  k.cx_px = 963.8;
  k.cy_px = 544.2;
  k.distortion = {-0.115, 0.062, 0.0007, -0.0004, -0.011};
  return k;
}

int category_number(const std::string& category) {
  const auto& all = frame_set_categories();
  const auto it = std::find(all.begin(), all.end(), category);
  return it == all.end() ? -1 : static_cast<int>(it - all.begin());
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

nlohmann::ordered_json px(const Eigen::Vector2d& p) { return nlohmann::ordered_json::array({p.x(), p.y()}); }

// The random category: scene i of condition i mod 8, as the random-scene test judges them, each
// with its own config (its layout, intrinsics where the condition gives them, the dim threshold).
void append_random_scenes(std::vector<FrameSetEntry>& out) {
  const auto& conditions = scene_conditions();
  for (int i = 0; i < kRandomFrames; ++i) {
    const SceneCondition c = conditions[static_cast<std::size_t>(i) % conditions.size()];
    const RandomScene r = random_scene(kRandomSeedBase + static_cast<std::uint64_t>(i), c);
    char name[64], config[64], camera[64];
    std::snprintf(name, sizeof name, "%s_%02d.jpg", kRandomCategory, i);
    std::snprintf(config, sizeof config, "%s_%02d.yaml", kRandomCategory, i);
    std::snprintf(camera, sizeof camera, "camera_%s_%02d.yml", kRandomCategory, i);
    out.push_back({kRandomCategory, i, name, config, r.spec, r.effector_mm, r.jpeg.quality, r.jpeg,
                   std::string(condition_name(c)), r.intrinsics_known ? std::string(camera) : std::string()});
  }
}

// A complete cdpr config: `what` names the frames it is for in its first comment line.
std::string config_yaml(const std::string& what, const SceneSpec& s, int threshold, const std::string& intrinsics) {
  std::ostringstream o;
  auto pt = [](const Eigen::Vector2d& p) {
    std::string r = "[";  // appended piecewise: GCC 12 warns falsely on chained operator+
    r += num(p.x());
    r += ", ";
    r += num(p.y());
    r += "]";
    return r;
  };
  o << "# cdpr config of " << what << " in this folder (written by cdpr sim record-frames).\n"
    << "# Same schema as config/default.yaml, which documents every key.\n"
    << "robot:\n"
    << "  anchors_mm: [" << pt(s.pulleys_mm[0]) << ", " << pt(s.pulleys_mm[1]) << ", " << pt(s.pulleys_mm[2]) << ", "
    << pt(s.pulleys_mm[3]) << "]\n"
    << "  platform_offsets_mm: [[0, 0], [0, 0], [0, 0], [0, 0]]\n"
    << "  pulley_radius_mm: 0\n"
    << "  home_mm: [" << num(0.5 * (s.pulleys_mm[0].x() + s.pulleys_mm[1].x())) << ", "
    << num(0.5 * (s.pulleys_mm[0].y() + s.pulleys_mm[3].y())) << "]\n"
    << "drives:\n"
    << "  full_steps_per_rev: 200\n"
    << "  microsteps: 16\n"
    << "  gear_ratio: 10\n"
    << "  drum_diameter_mm: 63.5\n"
    << "  cable_diameter_mm: 6.0\n"
    << "vision:\n"
    << "  excess_red_threshold: " << threshold << "\n"
    << "  measurement: auto\n"
    << "  effector: {size_mm: " << num(s.effector_size_mm) << "}\n"
    << "  effector_plane_offset_mm: " << num(s.effector_plane_offset_mm) << "\n"
    << "  fixed_landmarks:\n";
  for (const auto& f : s.fixed_landmarks) {
    o << "    - {name: " << f.name << ", size_mm: " << num(f.size_mm) << ", center_mm: " << pt(f.center_mm) << "}\n";
  }
  o << "camera:\n"
    << "  intrinsics_file: \"" << intrinsics << "\"\n";
  return o.str();
}

}  // namespace

const std::vector<std::string>& frame_set_categories() {
  static const std::vector<std::string> all{"clean", "noisy", "distortion", "tilt", "distractors", "dim", "parallax"};
  return all;
}

int category_jpeg_quality(const std::string& category) { return category == "noisy" ? 70 : 85; }

std::string category_intrinsics_file(const std::string& category) {
  if (category == "distortion" || category == "parallax") return std::string("camera_").append(category).append(".yml");
  return "";
}

Result<SceneSpec> category_spec(const std::string& category, int index, std::uint64_t seed) {
  const int cat = category_number(category);
  if (cat < 0) return fail("unknown frame category '" + category + "'");
  if (index < 0 || index > 99) return fail("frame index must be 0..99");
  SceneSpec s;
  s.seed = seed * 1000 + static_cast<std::uint64_t>(cat) * 100 + static_cast<std::uint64_t>(index);
  detail::SceneRng rng(s.seed ^ 0xCA7E5u);
  // The camera is set up by hand: never exactly centred or at a round distance, so landmark
  // edges fall at arbitrary sub-pixel positions.
  s.placement.target_mm = Eigen::Vector3d(470.0 + rng.uniform(-15.0, 15.0), 450.0 + rng.uniform(-15.0, 15.0), 0.0);
  s.placement.distance_mm = 1450.0 + rng.uniform(-20.0, 20.0);
  // Every camera has a little noise; the categories add their own troubles on top.
  s.read_noise_dn = 0.8;
  s.shot_noise_dn = 0.02;
  if (category == "noisy") {
    s.read_noise_dn = 2.5;
    s.shot_noise_dn = 0.15;
    s.defocus_sigma_px = 1.1;
    s.motion_blur_px = 3.0;
    s.motion_blur_angle_deg = rng.uniform(0.0, 180.0);
    s.vignetting = 0.12;
  } else if (category == "distortion") {
    s.camera = distorted_lens();
    s.defocus_sigma_px = 0.4;
  } else if (category == "tilt") {
    // About 10 degrees off fronto-parallel in all (5.5 and 8.5 about x and y), slightly rolled;
    // the four pulley landmarks span 1 m, so the frame is kept off the image's top and bottom.
    s.placement.target_mm.y() = 430.0 + 0.3 * (s.placement.target_mm.y() - 450.0);
    s.placement.distance_mm += 40.0;
    s.placement.tilt_x_deg = 5.5;
    s.placement.tilt_y_deg = -8.5;
    s.placement.roll_deg = 1.0;
    s.fixed_landmarks.push_back({"pulley_lr", 80.0, s.pulleys_mm[2]});
    s.fixed_landmarks.push_back({"pulley_ll", 80.0, s.pulleys_mm[3]});
  } else if (category == "distractors") {
    s.distractors.disks = 3;
    s.distractors.rectangles = 3;
    s.distractors.specks = 12;
    s.distractors.crossing_cables = true;
    s.distractors.crossing_cable_width_mm = rng.uniform(3.0, 5.0);
  } else if (category == "dim") {
    s.light_gain = 0.5;
    s.light_gradient = 0.4;
    s.light_gradient_angle_deg = rng.uniform(0.0, 360.0);
    s.vignetting = 0.15;
    s.read_noise_dn = 1.5;
    s.shot_noise_dn = 0.15;
  } else if (category == "parallax") {
    s.effector_plane_offset_mm = -25.0;
  }
  return s;
}

Result<std::vector<FrameSetEntry>> frame_set(int per_category, std::uint64_t seed) {
  if (per_category < 1 || per_category > 100) return fail("frames per category must be 1..100");
  std::vector<FrameSetEntry> out;
  // Stratified positions over the workspace (clear of the pulley landmarks): a 3 x 3 pattern of
  // cells visited in a per-category order, jittered within each cell.
  const Eigen::Vector2d lo(170, 170), hi(770, 760);
  for (const auto& category : frame_set_categories()) {
    const int cat = category_number(category);
    detail::SceneRng rng(seed * 7919 + static_cast<std::uint64_t>(cat));
    std::array<int, 9> cells{4, 0, 8, 2, 6, 1, 7, 3, 5};
    const int shift = static_cast<int>(rng.next() % 9);
    std::rotate(cells.begin(), cells.begin() + shift, cells.end());
    for (int i = 0; i < per_category; ++i) {
      auto spec = category_spec(category, i, seed);
      if (!spec) return std::unexpected(spec.error());
      const int cell = cells[static_cast<std::size_t>(i % 9)];
      const Eigen::Vector2d step = (hi - lo) / 3.0;
      const Eigen::Vector2d pos(lo.x() + step.x() * ((cell % 3) + rng.uniform(0.1, 0.9)),
                                lo.y() + step.y() * ((cell / 3) + rng.uniform(0.1, 0.9)));
      char name[64];
      std::snprintf(name, sizeof name, "%s_%02d.jpg", category.c_str(), i);
      out.push_back({category, i, name, category + ".yaml", *spec, pos, category_jpeg_quality(category), std::nullopt,
                     "", category_intrinsics_file(category)});
    }
  }
  append_random_scenes(out);
  return out;
}

std::string truth_json_line(const FrameSetEntry& e, const SceneTruth& t) {
  nlohmann::ordered_json j;
  j["image"] = e.image;
  j["category"] = e.category;
  j["config"] = e.config;
  j["effector_mm"] = px(t.effector_mm);
  j["jpeg_quality"] = e.jpeg_quality;
  nlohmann::ordered_json lms = nlohmann::ordered_json::array();
  for (const auto& l : t.landmarks) {
    nlohmann::ordered_json corners = nlohmann::ordered_json::array();
    for (const auto& c : l.corners_px) corners.push_back(px(c));
    lms.push_back({{"name", l.name}, {"size_mm", l.size_mm}, {"center_px", px(l.center_px)}, {"corners_px", corners}});
  }
  j["landmarks"] = lms;
  nlohmann::ordered_json ds = nlohmann::ordered_json::array();
  for (const auto& d : t.distractors) ds.push_back({{"kind", d.kind}, {"center_px", px(d.center_px)}});
  j["distractors"] = ds;
  return j.dump();
}

std::string category_config_yaml(const std::string& category, const SceneSpec& s) {
  // Dim light halves the excess red of the landmarks (down to ~30 on the dark side), so this
  // set-up lowers the binarisation threshold as a user would.
  return config_yaml("the '" + category + "' frames", s, category == "dim" ? 20 : 38, category_intrinsics_file(category));
}

std::string entry_config_yaml(const FrameSetEntry& e) {
  if (e.category != kRandomCategory) return category_config_yaml(e.category, e.spec);
  std::string what = e.image;
  what += " (random scene, condition ";
  what += e.condition;
  what += ", seed ";
  what += std::to_string(kRandomSeedBase + static_cast<std::uint64_t>(e.index));
  what += ")";
  return config_yaml(what, e.spec, e.condition == "dim_gradient" ? 20 : 38, e.intrinsics_file);
}

Result<void> write_intrinsics_yaml(const std::string& path, const CameraIntrinsics& k) {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) return fail("cannot write " + path);
    const cv::Matx33d m(k.fx_px, 0, k.cx_px, 0, k.fy_px, k.cy_px, 0, 0, 1);
    const cv::Mat d = (cv::Mat_<double>(1, 5) << k.distortion[0], k.distortion[1], k.distortion[2],
                       k.distortion[3], k.distortion[4]);
    fs << "camera_matrix" << cv::Mat(m);
    fs << "distortion_coefficients" << d;
    fs << "image_width" << k.width_px;
    fs << "image_height" << k.height_px;
  } catch (const cv::Exception& e) {
    return fail("cannot write " + path + ": " + e.what());
  }
  return {};
}

namespace {

Result<void> write_bytes(const std::string& path, const void* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return fail("cannot write " + path);
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f.flush()) return fail("cannot write " + path);
  return {};
}

}  // namespace

Result<void> write_frame_set(const std::string& dir, int per_category, std::uint64_t seed,
                             const std::function<void(const std::string&, std::size_t)>& progress) {
  auto entries = frame_set(per_category, seed);
  if (!entries) return std::unexpected(entries.error());
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail("cannot create " + dir + ": " + ec.message());
  auto wrote = [&](const std::string& name, std::size_t bytes) {
    if (progress) progress(dir + "/" + name, bytes);
  };
  std::string truth;
  std::string last_config;
  for (const auto& e : *entries) {
    if (e.config != last_config) {
      last_config = e.config;
      const std::string cfg = entry_config_yaml(e);
      if (auto ok = write_bytes(dir + "/" + e.config, cfg.data(), cfg.size()); !ok) return ok;
      wrote(e.config, cfg.size());
      if (const std::string& k = e.intrinsics_file; !k.empty()) {
        if (auto ok = write_intrinsics_yaml(dir + "/" + k, e.spec.camera); !ok) return ok;
        wrote(k, 0);
      }
    }
    auto frame = render_scene(e.spec, e.effector_mm);
    if (!frame) return fail(e.image + ": " + frame.error().message);
    const auto bytes = e.jpeg ? encode_jpeg(frame->image, *e.jpeg) : encode_jpeg(frame->image, e.jpeg_quality);
    if (!bytes) return fail(e.image + ": " + bytes.error().message);
    if (auto ok = write_bytes(dir + "/" + e.image, bytes->data(), bytes->size()); !ok) return ok;
    wrote(e.image, bytes->size());
    truth += truth_json_line(e, frame->truth);
    truth += "\n";
  }
  if (auto ok = write_bytes(dir + "/truth.jsonl", truth.data(), truth.size()); !ok) return ok;
  wrote("truth.jsonl", truth.size());
  return {};
}

}  // namespace cdpr::sim
