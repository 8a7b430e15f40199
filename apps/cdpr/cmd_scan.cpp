// `cdpr scan calibrate-plane|calibrate-axis`: profile scanning by laser light-plane
// sectioning. Bad input (a missing image, a plan that does not match the images, a board not
// found, a view with no trace) is one line and exit 2; results are written atomically.
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "command.hpp"
#include "scan_inputs.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/scan/axis_calibration.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/scan/segment.hpp"

namespace cdpr::cli {

namespace {

struct PlaneArgs {
  std::string board = "13x9";
  double square_mm = 2.5;
  std::string camera;
  std::string out;
  std::string image;
};

struct AxisArgs {
  std::string plane;
  std::string plan;
  double radius_mm = 21.5;
  std::string out;
  std::vector<std::string> images;
};

void run_plane(const PlaneArgs& a, Context& ctx) {
  scan::BoardSpec b;
  if (std::sscanf(a.board.c_str(), "%dx%d", &b.cols, &b.rows) != 2 || b.cols < 3 || b.rows < 3) {
    throw UsageError("--board: expected COLSxROWS inner corners (e.g. 13x9), got '" + a.board + "'");
  }
  b.square_mm = a.square_mm;
  std::optional<scan::Lens> lens;
  if (!a.camera.empty()) {
    auto l = scan::parse_camera_yaml(read_text_file(a.camera));
    if (!l) throw UsageError(a.camera + ": " + l.error().message);
    lens = *l;
  }
  const GrayImage img = read_gray(a.image);
  auto c = scan::calibrate_plane(img.view(), b, lens);
  if (!c) throw UsageError(a.image + ": " + c.error().message);
  if (auto w = write_file_atomically(a.out, scan::format_plane_yaml(*c)); !w) throw UsageError(w.error().message);
  print_json({{"out", a.out},
              {"corners", c->corners},
              {"reprojection_rms_px", c->rms_px},
              {"reprojection_rms_mm", c->rms_mm},
              {"reprojection_max_mm", c->max_mm},
              {"distortion", lens.has_value()}});
  ctx.exit_code = 0;
}

void run_axis(const AxisArgs& a, Context& ctx) {
  const scan::PlaneCalibration plane = read_plane(a.plane);
  const auto views = match_plan(a.plan, a.images);
  std::vector<scan::AxisView> fits;
  for (const auto& v : views) {
    const GrayImage img = read_gray(v.path);
    auto seg = scan::plane_segment(img.view(), plane);
    if (!seg) throw UsageError(v.path + ": " + seg.error().message);
    auto fit = scan::fit_circle(seg->points_mm, seg->confidence);
    if (!fit) throw UsageError(v.path + ": " + fit.error().message);
    fits.push_back({v.entry.image, v.entry.angle_deg, v.entry.offset_mm, *fit});
  }
  auto axis = scan::combine_axis_views(std::move(fits), a.radius_mm);
  if (!axis) throw UsageError(axis.error().message);
  if (auto w = write_file_atomically(a.out, scan::format_axis_yaml(*axis)); !w) throw UsageError(w.error().message);
  nlohmann::json per = nlohmann::json::array();
  for (const auto& v : axis->views) {
    per.push_back({{"image", v.image},
                   {"angle_deg", v.angle_deg},
                   {"centre_mm", {v.fit.centre.x(), v.fit.centre.y()}},
                   {"radius_mm", v.fit.radius},
                   {"sigma_r_mm", v.fit.sigma_r},
                   {"points", v.fit.n}});
  }
  print_json({{"out", a.out},
              {"radius_mm", axis->radius_mm},
              {"radius_error_mm", axis->radius_mm - a.radius_mm},
              {"radius_std_mm", axis->radius_std_mm},
              {"radius_se_mm", axis->radius_se_mm},
              {"f_cyl", axis->f_cyl},
              {"f_cyl_sigma", axis->f_cyl_sigma},
              {"views", per}});
  ctx.exit_code = 0;
}

}  // namespace

void add_scan_command(CLI::App& app, Context& ctx) {
  CLI::App* cmd = app.add_subcommand("scan", "Profile scanning by laser light-plane sectioning");
  cmd->require_subcommand(1);

  auto p = std::make_shared<PlaneArgs>();
  CLI::App* cp = cmd->add_subcommand("calibrate-plane", "Image-to-laser-plane homography from a chessboard in the plane");
  cp->add_option("--board", p->board, "inner corners COLSxROWS")->capture_default_str();
  cp->add_option("--square-mm", p->square_mm, "square size, mm")->capture_default_str()->check(CLI::PositiveNumber);
  cp->add_option("--camera", p->camera, "camera YAML from `cdpr calibrate camera` (removes lens distortion)");
  cp->add_option("--out", p->out, "plane YAML (written atomically)")->required();
  cp->add_option("image", p->image, "image of the board in the laser plane")->required();
  cp->callback([p, &ctx] { run_plane(*p, ctx); });

  auto x = std::make_shared<AxisArgs>();
  CLI::App* cx = cmd->add_subcommand("calibrate-axis", "Axis per view and the radius check from a calibration cylinder");
  cx->add_option("--plane", x->plane, "plane YAML from calibrate-plane")->required();
  cx->add_option("--plan", x->plan, "PLAN.csv: image,offset_mm,angle_deg")->required();
  cx->add_option("--radius-mm", x->radius_mm, "the cylinder's true radius")->capture_default_str()->check(CLI::PositiveNumber);
  cx->add_option("--out", x->out, "axis YAML (written atomically)")->required();
  cx->add_option("images", x->images, "the cylinder's images, one per plan row")->required();
  cx->callback([x, &ctx] { run_axis(*x, ctx); });

}

}  // namespace cdpr::cli
