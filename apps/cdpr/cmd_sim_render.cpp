// `cdpr sim render`: one synthetic camera frame (and its exact truth as a JSON line) for a given
// effector pose and scene, or a random scene of a condition (`--random-seed N --condition NAME`,
// random_scene.hpp: pose, surroundings and JPEG options from the seed); `cdpr sim record-frames --out DIR`: regenerates the recorded frame
// set of data/frames (images, truth.jsonl, per-category configs and intrinsics), bit for bit.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/sim/random_scene.hpp"
#include "cdpr/sim/scene.hpp"
#include "cdpr/sim/scene_frameset.hpp"

namespace cdpr::cli {

namespace {

struct RenderArgs {
  std::string category = "clean";
  int index = 0;
  std::uint64_t seed = sim::kFrameSetSeed;
  std::vector<double> effector{470.0, 450.0};
  std::string out;
  int quality = -1;
  double read_noise_dn = 0, defocus_px = 0, motion_blur_px = 0, tilt_x_deg = 0, tilt_y_deg = 0;
  double distance_mm = 0, offset_mm = 0, light_gain = 0;
  bool distractors = false;
  std::uint64_t random_seed = 0;
  std::string condition = "surroundings";
};

struct RecordArgs {
  std::string out = "data/frames";
  int per_category = sim::kFramesPerCategory;
  std::uint64_t seed = sim::kFrameSetSeed;
};

void write_file(const std::string& path, const void* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw UsageError("cannot write " + path);
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f.flush()) throw UsageError("cannot write " + path);
}

std::vector<std::uint8_t> encode_for(const std::string& path, const sim::Image& img, const sim::JpegOptions& jpeg) {
  const std::string ext = std::filesystem::path(path).extension().string();
  auto bytes = (ext == ".png") ? sim::encode_png(img)
               : (ext == ".jpg" || ext == ".jpeg") ? sim::encode_jpeg(img, jpeg)
                                                   : throw UsageError("--out must end in .jpg, .jpeg or .png: " + path);
  if (!bytes) throw UsageError(bytes.error().message);
  return *bytes;
}

void finite_or_throw(double v, const char* what) {
  if (!std::isfinite(v)) throw UsageError(std::string(what) + " must be a finite number");
}

// The scene to render: a frame-set category's, or a random scene of a condition.
sim::RandomScene base_scene(const RenderArgs& a, bool random) {
  if (random) {
    const auto c = sim::condition_from_name(a.condition);
    if (!c) {
      std::string names;
      for (auto k : sim::scene_conditions()) names.append(" ").append(sim::condition_name(k));
      throw UsageError("--condition must be one of:" + names + " (got '" + a.condition + "')");
    }
    return sim::random_scene(a.random_seed, *c);
  }
  auto spec = sim::category_spec(a.category, a.index, a.seed);
  if (!spec) throw UsageError(spec.error().message);
  sim::RandomScene r;
  r.spec = std::move(*spec);
  r.jpeg = {sim::category_jpeg_quality(a.category), 420, sim::JpegOptions::Encoder::opencv};
  return r;
}

/// The options of `sim render` whose presence matters (given: they override the scene's value).
struct RenderGiven {
  CLI::Option *quality, *noise, *defocus, *motion, *tx, *ty, *dist, *off, *gain, *random, *effector;
};

/// `sim render`: one frame written to --out, its ground truth as a JSON line on stdout.
void render_frame(const RenderArgs& a, const RenderGiven& g, Context& ctx) {
  const bool random = g.random->count() > 0;
  sim::RandomScene scene = base_scene(a, random);
  sim::SceneSpec* spec = &scene.spec;
  const Eigen::Vector2d eff =
      random && g.effector->count() == 0 ? scene.effector_mm : Eigen::Vector2d(a.effector[0], a.effector[1]);
  finite_or_throw(eff.x(), "--effector");
  finite_or_throw(eff.y(), "--effector");
  auto set = [](CLI::Option* o, double v, double& field, const char* name, double lo, double hi) {
    if (o->count() == 0) return;
    if (!std::isfinite(v) || v < lo || v > hi) {
      char msg[160];
      std::snprintf(msg, sizeof msg, "%s must be a number in [%g, %g]", name, lo, hi);
      throw UsageError(msg);
    }
    field = v;
  };
  set(g.noise, a.read_noise_dn, spec->read_noise_dn, "--read-noise-dn", 0, 100);
  set(g.defocus, a.defocus_px, spec->defocus_sigma_px, "--defocus-px", 0, 20);
  set(g.motion, a.motion_blur_px, spec->motion_blur_px, "--motion-blur-px", 0, 50);
  set(g.tx, a.tilt_x_deg, spec->placement.tilt_x_deg, "--tilt-x-deg", -45, 45);
  set(g.ty, a.tilt_y_deg, spec->placement.tilt_y_deg, "--tilt-y-deg", -45, 45);
  set(g.dist, a.distance_mm, spec->placement.distance_mm, "--distance-mm", 200, 10000);
  set(g.off, a.offset_mm, spec->effector_plane_offset_mm, "--effector-plane-offset-mm", -500, 500);
  set(g.gain, a.light_gain, spec->light_gain, "--light-gain", 0, 10);
  if (a.distractors) {
    spec->distractors.disks = 3;
    spec->distractors.rectangles = 3;
    spec->distractors.specks = 12;
    spec->distractors.crossing_cables = true;
  }
  if (g.quality->count() > 0) {
    if (a.quality < 1 || a.quality > 100) throw UsageError("--quality must be 1..100");
    scene.jpeg.quality = a.quality;
  }
  auto frame = sim::render_scene(*spec, eff);
  if (!frame) throw UsageError(frame.error().message);
  const auto bytes = encode_for(a.out, frame->image, scene.jpeg);
  write_file(a.out, bytes.data(), bytes.size());
  const std::string category = random ? std::string(sim::condition_name(scene.condition)) : a.category;
  sim::FrameSetEntry e{category, a.index, std::filesystem::path(a.out).filename().string(),
                       random ? std::string() : a.category + ".yaml", *spec, eff, scene.jpeg.quality,
                       std::nullopt, "", ""};
  std::cout << sim::truth_json_line(e, frame->truth) << "\n" << std::flush;
  if (random) {
    const bool tj = scene.jpeg.encoder == sim::JpegOptions::Encoder::turbojpeg;
    std::cerr << "random scene: condition " << category << ", effector " << eff.x() << " " << eff.y() << " mm, JPEG "
              << (tj ? "turbojpeg " : "opencv ") << scene.jpeg.subsampling << " q" << scene.jpeg.quality
              << ", intrinsics " << (scene.intrinsics_known ? "known" : "unknown") << "\n";
  }
  ctx.exit_code = 0;
}

}  // namespace

void add_sim_render_command(CLI::App& app, Context& ctx) {
  CLI::App& sim = sim_subcommand(app);

  auto a = std::make_shared<RenderArgs>();
  CLI::App* render = sim.add_subcommand("render", "Render one camera frame; prints its ground truth as JSON");
  render->add_option("--category", a->category, "scene preset: clean noisy distortion tilt distractors dim parallax")
      ->capture_default_str();
  render->add_option("--index", a->index, "frame index within the category (seeds the scene)")->capture_default_str();
  render->add_option("--seed", a->seed, "base seed")->capture_default_str();
  render->add_option("--effector", a->effector, "effector X Y in mm")->expected(2)->capture_default_str();
  render->add_option("--out", a->out, "output image (.jpg or .png)")->required();
  auto* o_quality = render->add_option("--quality", a->quality, "JPEG quality 1..100 (default: the category's)");
  auto* o_noise = render->add_option("--read-noise-dn", a->read_noise_dn, "sensor read noise sigma, DN");
  auto* o_defocus = render->add_option("--defocus-px", a->defocus_px, "Gaussian defocus sigma, px");
  auto* o_motion = render->add_option("--motion-blur-px", a->motion_blur_px, "motion blur length, px");
  auto* o_tx = render->add_option("--tilt-x-deg", a->tilt_x_deg, "camera tilt about the world x axis, deg");
  auto* o_ty = render->add_option("--tilt-y-deg", a->tilt_y_deg, "camera tilt about the world y axis, deg");
  auto* o_dist = render->add_option("--distance-mm", a->distance_mm, "camera distance from the plane, mm");
  auto* o_off = render->add_option("--effector-plane-offset-mm", a->offset_mm, "z of the effector plane, mm");
  auto* o_gain = render->add_option("--light-gain", a->light_gain, "overall illumination (1 = normal)");
  render->add_flag("--distractors", a->distractors, "add red disks, rectangles, specks and crossing cables");
  auto* o_random = render->add_option("--random-seed", a->random_seed,
                                      "render a random scene of --condition from this seed (pose, surroundings, JPEG)");
  render->add_option("--condition", a->condition,
                     "random scene condition: light_noise noisy_blur dim_gradient distortion tilt plane_offset "
                     "distractors surroundings")
      ->capture_default_str();
  auto* o_effector = render->get_option("--effector");
  const RenderGiven given{o_quality, o_noise, o_defocus, o_motion, o_tx, o_ty, o_dist, o_off, o_gain, o_random, o_effector};
  render->callback([a, &ctx, given] { render_frame(*a, given, ctx); });

  auto r = std::make_shared<RecordArgs>();
  CLI::App* record = sim.add_subcommand("record-frames", "Regenerate the recorded frame set (data/frames)");
  record->add_option("--out", r->out, "output folder")->capture_default_str();
  record->add_option("--per-category", r->per_category, "frames per category")->capture_default_str();
  record->add_option("--seed", r->seed, "base seed")->capture_default_str();
  record->callback([r, &ctx] {
    auto ok = sim::write_frame_set(r->out, r->per_category, r->seed, [](const std::string& file, std::size_t bytes) {
      std::cerr << "wrote " << file << " (" << bytes << " bytes)\n";
    });
    if (!ok) throw UsageError(ok.error().message);
    ctx.exit_code = 0;
  });
}

}  // namespace cdpr::cli
