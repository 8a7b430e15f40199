#include "cdpr/sim/sim_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

const std::array<const char*, 7>& sim_camera_scenes() {
  // Mirrors sim::frame_set_categories(); core may not include sim/, a sim test checks they agree.
  static const std::array<const char*, 7> all{"clean", "noisy", "distortion", "tilt", "distractors", "dim", "parallax"};
  return all;
}

namespace {

SimFault parse_fault(YamlMap& f) {
  SimFault out;
  std::string kind;
  f.require("kind", kind);
  if (kind == "creep") {
    out.kind = SimFault::Kind::creep;
  } else if (kind == "slip") {
    out.kind = SimFault::Kind::slip;
  } else if (kind == "drum") {
    out.kind = SimFault::Kind::drum;
  } else if (kind == "anchor") {
    out.kind = SimFault::Kind::anchor;
  } else if (kind == "camera") {
    out.kind = SimFault::Kind::camera;
  } else {
    f.fail("kind", "expected one of creep, slip, drum, anchor, camera; got '" + kind + "'");
  }
  if (out.kind != SimFault::Kind::camera) {
    f.require(out.kind == SimFault::Kind::anchor ? "anchor" : "cable", out.index, Range{0, kCables - 1});
  }
  f.require("at_s", out.at_s, Range{0, 1e7});
  if (out.kind == SimFault::Kind::creep) f.require("duration_s", out.duration_s, Range{1e-3, 1e7});
  if (out.kind == SimFault::Kind::camera) {
    f.require("px", out.amount, Range{-100, 100});
  } else if (out.kind == SimFault::Kind::anchor) {
    f.require("mm", out.amount, Range{-100, 100});
  } else if (out.kind == SimFault::Kind::drum) {
    f.require("percent", out.amount.x(), Range{-10, 10});
  } else {
    f.require("mm", out.amount.x(), Range{-100, 100});
  }
  f.finish();
  return out;
}

}  // namespace

void parse_sim_section(YamlMap& m, SimConfig& out) {
  int seed = static_cast<int>(out.seed);
  if (m.read("seed", seed, Range{0, 2147483647})) out.seed = static_cast<std::uint64_t>(seed);
  if (auto b = m.map("board")) {
    b->read("classic", out.board.classic);
    b->read("rx_buffer_bytes", out.board.rx_buffer_bytes, Range{0, 65536});
    if (out.board.rx_buffer_bytes != 0 && out.board.rx_buffer_bytes < 64) {
      b->fail("rx_buffer_bytes", "must be 0 (default) or at least 64");
    }
    b->read("planner_blocks", out.board.planner_blocks, Range{0, 1024});
    if (out.board.planner_blocks == 1) b->fail("planner_blocks", "must be 0 (default) or at least 2");
    b->read("preload_settings", out.board.preload_settings);
    b->read("garbage_line_rate", out.board.garbage_line_rate, Range{0, 1});
    b->finish();
  }
  if (auto g = m.map("true_geometry")) {
    g->read("anchor_offsets_mm", out.true_geometry.anchor_offsets_mm, Range{-100, 100});
    if (g->read("effective_diameter_mm", out.true_geometry.effective_diameter_mm, Range{0, 2000})) {
      const auto& d = out.true_geometry.effective_diameter_mm;
      const bool all_zero = d[0] == 0 && d[1] == 0 && d[2] == 0 && d[3] == 0;
      for (double v : d) {
        if (!all_zero && v < 1) g->fail("effective_diameter_mm", "all 0 (nominal) or each at least 1 mm");
      }
    }
    g->read("zero_length_error_mm", out.true_geometry.zero_length_error_mm, Range{-100, 100});
    g->read("cable_stiffness_N_per_mm", out.true_geometry.cable_stiffness_N_per_mm, Range{1, 1e7});
    g->finish();
  }
  if (m.has("faults")) {
    out.faults.clear();
    for (auto& f : m.map_list("faults")) out.faults.push_back(parse_fault(f));
  }
  if (auto c = m.map("camera")) {
    if (c->read("scene", out.camera.scene)) {
      bool known = false;
      std::string list;
      for (const char* s : sim_camera_scenes()) {
        known = known || out.camera.scene == s;
        if (!list.empty()) list.append(", ");
        list.append(s);
      }
      if (!known) {
        std::string why = "expected one of ";
        why.append(list).append("; got '").append(out.camera.scene).append("'");
        c->fail("scene", why);
      }
    }
    c->read("jpeg_quality", out.camera.jpeg_quality, Range{1, 100});
    c->read("rate_hz", out.camera.rate_hz, Range{0, 1000});
    if (!(out.camera.rate_hz > 0)) c->fail("rate_hz", "must be positive");
    c->read("latency_s", out.camera.latency_s, Range{0, 10});
    c->finish();
  }
  m.finish();
}

}  // namespace cdpr
