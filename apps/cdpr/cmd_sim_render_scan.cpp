// `cdpr sim render-scan --solid cylinder|connector --out DIR`: the scan head's camera images of
// the laser trace for a plan of views (PLAN.csv, or --sections x --views), each image's exact
// trace truth (truth/<image>.csv) and the scene's (truth.json: solid, axis, volume), or with
// --board the calibration chessboard laid in the laser plane. The folder appears whole or not.
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "command.hpp"
#include "out_dir.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/sim/scan_render.hpp"

namespace cdpr::cli {

namespace {

struct ScanRenderArgs {
  std::string solid = "cylinder";
  std::string plan;
  int sections = 20, views = 8;
  double first_offset_mm = 2.5, pitch_mm = 1.0;
  std::string out;
  std::uint64_t seed = 1;
  double noise_dn = 1.0, speckle = 0.0, blur_px = 0.5, specular_dn = 0.0, ambient_dn = 6.0, albedo = 1.0;
  double peak_dn = 200.0;
  std::vector<double> axis{0.4, -0.3};
  bool board = false;
};

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw UsageError("cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string png_of(const sim::ScanFrame& f) {
  std::vector<std::uint8_t> bytes;
  const cv::Mat m(f.height, f.width, CV_8U, const_cast<std::uint8_t*>(f.gray.data()));
  if (!cv::imencode(".png", m, bytes)) throw UsageError("PNG encoding failed");
  return {bytes.begin(), bytes.end()};
}

std::string truth_csv(const sim::ScanFrame& f) {
  std::string s = "run,px_x,px_y,plane_x_mm,plane_y_mm,object_x_mm,object_y_mm\n";
  char buf[160];
  for (std::size_t r = 0; r < f.runs.size(); ++r) {
    for (const auto& p : f.runs[r]) {
      std::snprintf(buf, sizeof buf, "%zu,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", r, p.px.x(), p.px.y(), p.plane_mm.x(),
                    p.plane_mm.y(), p.object_mm.x(), p.object_mm.y());
      s += buf;
    }
  }
  return s;
}

sim::ScanScene scene_of(const ScanRenderArgs& a) {
  sim::ScanScene s;
  if (a.solid == "connector") {
    s.solid.kind = sim::ScanSolid::Kind::connector;
  } else if (a.solid != "cylinder") {
    throw UsageError("--solid must be cylinder or connector, got '" + a.solid + "'");
  }
  auto in = [](double v, double lo, double hi, const char* name) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      throw UsageError(std::string(name) + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return v;
  };
  s.effects.read_noise_dn = in(a.noise_dn, 0, 50, "--noise-dn");
  s.effects.speckle = in(a.speckle, 0, 1, "--speckle");
  s.effects.blur_px = in(a.blur_px, 0, 5, "--blur-px");
  s.effects.specular_dn = in(a.specular_dn, 0, 5000, "--specular-dn");
  s.effects.ambient_dn = in(a.ambient_dn, 0, 200, "--ambient-dn");
  s.effects.albedo = in(a.albedo, 0.01, 1, "--albedo");
  s.effects.peak_dn = in(a.peak_dn, 1, 5000, "--peak-dn");
  s.axis_mm = {in(a.axis[0], -5, 5, "--axis"), in(a.axis[1], -5, 5, "--axis")};
  return s;
}

std::string truth_json(const sim::ScanScene& s) {
  nlohmann::json j = {{"solid", s.solid.kind == sim::ScanSolid::Kind::cylinder ? "cylinder" : "connector"},
                      {"radius_mm", s.solid.radius_mm},
                      {"length_mm", s.solid.length_mm},
                      {"volume_mm3", s.solid.volume_mm3()},
                      {"axis_mm", {s.axis_mm.x(), s.axis_mm.y()}},
                      {"camera",
                       {{"width", s.camera.width},
                        {"height", s.camera.height},
                        {"fx", s.camera.fx()},
                        {"fy", s.camera.fy()},
                        {"distance_mm", s.camera.distance_mm},
                        {"inclination_deg", s.camera.inclination_deg}}}};
  if (s.solid.kind == sim::ScanSolid::Kind::connector) {
    j["step_z_mm"] = s.solid.step_z_mm;
    j["width_mm"] = s.solid.width_mm;
    j["height_mm"] = s.solid.height_mm;
  }
  return j.dump(2) + "\n";
}

void render_board(const ScanRenderArgs& a, const sim::ScanScene& s, Context& ctx) {
  OutDir dir(a.out);
  sim::PlaneBoard b;
  auto f = sim::render_plane_board(s.camera, b, s.effects, a.seed);
  if (!f) throw UsageError(f.error().message);
  dir.write("board.png", png_of(*f));
  const nlohmann::json j = {{"cols", b.cols}, {"rows", b.rows}, {"square_mm", b.square_mm},
                            {"origin_mm", {b.origin_mm.x(), b.origin_mm.y()}}, {"angle_deg", b.angle_deg}};
  dir.write("board.json", j.dump(2) + "\n");
  dir.commit();
  print_json({{"out", a.out}, {"board", j}});
  ctx.exit_code = 0;
}

void render_scan(const ScanRenderArgs& a, Context& ctx) {
  const sim::ScanScene s = scene_of(a);
  if (a.board) return render_board(a, s, ctx);
  std::vector<scan::PlanEntry> plan;
  if (!a.plan.empty()) {
    auto p = scan::parse_plan_csv(read_text(a.plan));
    if (!p) throw UsageError(a.plan + ": " + p.error().message);
    plan = std::move(*p);
  } else {
    if (a.sections < 1 || a.views < 1 || a.sections * a.views > 10000) throw UsageError("--sections and --views must be >= 1");
    plan = scan::regular_plan(a.sections, a.views, a.first_offset_mm, a.pitch_mm);
  }
  OutDir dir(a.out);
  std::uint64_t seed = a.seed;
  for (const auto& e : plan) {
    auto f = sim::render_scan(s, {e.offset_mm, e.angle_deg}, seed++);
    if (!f) throw UsageError(e.image + ": " + f.error().message);
    dir.write(e.image, png_of(*f));
    dir.write("truth/" + e.image + ".csv", truth_csv(*f));
  }
  dir.write("PLAN.csv", scan::format_plan_csv(plan));
  dir.write("truth.json", truth_json(s));
  dir.commit();
  print_json({{"out", a.out}, {"images", plan.size()}, {"solid", a.solid}, {"volume_mm3", s.solid.volume_mm3()}});
  ctx.exit_code = 0;
}

}  // namespace

void add_sim_render_scan_command(CLI::App& app, Context& ctx) {
  CLI::App& sim = sim_subcommand(app);
  auto a = std::make_shared<ScanRenderArgs>();
  CLI::App* c = sim.add_subcommand("render-scan", "Render the scan head's laser-trace images with exact truth");
  c->add_option("--solid", a->solid, "cylinder (r 21.5 mm) or connector (24 mm prism)")->capture_default_str();
  c->add_option("--plan", a->plan, "PLAN.csv (image,offset_mm,angle_deg); default: --sections x --views");
  c->add_option("--sections", a->sections, "sections along the axis")->capture_default_str();
  c->add_option("--views", a->views, "views per section, evenly over 360 deg")->capture_default_str();
  c->add_option("--first-offset-mm", a->first_offset_mm, "offset of the first section")->capture_default_str();
  c->add_option("--pitch-mm", a->pitch_mm, "section spacing")->capture_default_str();
  c->add_option("--out", a->out, "output folder (must not exist or be empty)")->required();
  c->add_option("--seed", a->seed, "noise seed of the first image")->capture_default_str();
  c->add_option("--noise-dn", a->noise_dn, "sensor noise sigma, DN")->capture_default_str();
  c->add_option("--speckle", a->speckle, "speckle contrast 0..1")->capture_default_str();
  c->add_option("--blur-px", a->blur_px, "lens blur sigma, px")->capture_default_str();
  c->add_option("--specular-dn", a->specular_dn, "a glint on the trace, peak DN")->capture_default_str();
  c->add_option("--ambient-dn", a->ambient_dn, "ambient light, DN")->capture_default_str();
  c->add_option("--albedo", a->albedo, "surface reflectance (dark object < 0.3)")->capture_default_str();
  c->add_option("--peak-dn", a->peak_dn, "laser line peak on a white surface, DN")->capture_default_str();
  c->add_option("--axis", a->axis, "where the axis crosses the laser plane, mm")->expected(2)->capture_default_str();
  c->add_flag("--board", a->board, "render the calibration chessboard in the laser plane instead (board.png)");
  c->callback([a, &ctx] { render_scan(*a, ctx); });
}

}  // namespace cdpr::cli
