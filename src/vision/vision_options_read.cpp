#include "cdpr/vision/vision_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_vision_section(YamlMap& m, VisionConfig& out) {
  m.read("excess_red_threshold", out.excess_red_threshold, Range{1, 255});
  if (m.read("measurement", out.measurement)) {
    const std::string& s = out.measurement;
    if (s != "scale" && s != "similarity" && s != "homography" && s != "pose" && s != "auto") {
      m.fail("measurement", "expected one of scale, similarity, homography, pose, auto; got '" + s + "'");
    }
  }
  if (auto eff = m.map("effector")) {
    eff->read("size_mm", out.effector_size_mm, Range{1, 2000});
    eff->finish();
  }
  m.read("effector_plane_offset_mm", out.effector_plane_offset_mm, Range{-1000, 1000});
  if (m.has("fixed_landmarks")) {
    std::vector<FixedLandmarkConfig> list;
    for (auto& lm : m.map_list("fixed_landmarks")) {
      FixedLandmarkConfig f;
      lm.require("name", f.name);
      lm.require("size_mm", f.size_mm, Range{1, 2000});
      lm.require("center_mm", f.center_mm, Range{-1e5, 1e5});
      lm.finish();
      list.push_back(f);
    }
    if (list.empty()) m.fail("fixed_landmarks", "at least one fixed landmark is needed");
    out.fixed_landmarks = std::move(list);
  }
  m.read("min_landmark_px", out.min_landmark_px, Range{4, 2000});
  m.read("max_landmark_px", out.max_landmark_px, Range{4, 4000});
  if (out.max_landmark_px < out.min_landmark_px) {
    m.fail("max_landmark_px", "must be at least min_landmark_px");
  }
  m.read("square_tolerance", out.square_tolerance, Range{0.01, 1.0});
  m.read("erode_iterations", out.erode_iterations, Range{0, 5});
  m.read("edge_window_px", out.edge_window_px, Range{1, 10});
  m.read("refine_luma", out.refine_luma);
  m.read("tracking", out.tracking);
  m.read("tracking_margin_px", out.tracking_margin_px, Range{4, 500});
  m.read("fixed_moved_px", out.fixed_moved_px, Range{0.01, 10});
  m.read("fixed_refit_frames", out.fixed_refit_frames, Range{1, 100000});
  for (std::size_t i = 0; i < out.fixed_landmarks.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (out.fixed_landmarks[i].name == out.fixed_landmarks[j].name) {
        m.fail("fixed_landmarks", "duplicate landmark name '" + out.fixed_landmarks[i].name + "'");
      }
    }
    if (out.fixed_landmarks[i].name == "effector") {
      m.fail("fixed_landmarks", "the name 'effector' is reserved for the effector landmark");
    }
  }
  m.finish();
}

void parse_camera_section(YamlMap& m, CameraConfig& out, const std::string& config_dir) {
  if (m.read("intrinsics_file", out.intrinsics_file) && !out.intrinsics_file.empty() &&
      out.intrinsics_file.front() != '/') {
    out.intrinsics_file = config_dir + "/" + out.intrinsics_file;
  }
  m.finish();
}

}  // namespace cdpr
