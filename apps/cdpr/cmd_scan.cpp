// `cdpr scan calibrate-plane|calibrate-axis|reconstruct`: profile scanning by laser light-plane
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
#include "out_dir.hpp"
#include "scan_inputs.hpp"
#include "scan_report.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/scan/axis_calibration.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/mesh.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/scan/reconstruct.hpp"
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

struct ReconstructArgs {
  std::string plane;
  std::string axis;
  std::string plan;
  std::string out;
  int ring_points = 720;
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

// Everything is read and computed before the output folder is made, and the folder appears whole.
void run_reconstruct(const ReconstructArgs& a, Context& ctx) {
  const scan::PlaneCalibration plane = read_plane(a.plane);
  auto axis = scan::parse_axis_yaml(read_text_file(a.axis));
  if (!axis) throw UsageError(a.axis + ": " + axis.error().message);
  const auto planned = match_plan(a.plan, a.images);
  std::vector<GrayImage> grey;
  grey.reserve(planned.size());
  for (const auto& v : planned) grey.push_back(read_gray(v.path));
  std::vector<scan::ScanImage> images;
  for (std::size_t i = 0; i < planned.size(); ++i) images.push_back({grey[i].view(), planned[i].entry});
  auto rec = scan::reconstruct_scan(images, plane, *axis);
  if (!rec) throw UsageError(rec.error().message);
  std::vector<scan::StackSection> stack;
  for (const auto& s : rec->sections) stack.push_back({s.offset_mm, s.profile.profile});
  auto mesh = scan::stack_mesh(stack, a.ring_points);
  if (!mesh) throw UsageError(mesh.error().message);
  const scan::MeshCheck check = scan::check_mesh(*mesh);
  if (!check.watertight()) throw UsageError("the stacked mesh is not closed (a profile crosses itself)");
  const double volume = scan::mesh_volume(*mesh);
  const std::size_t shown = rec->sections.size() / 2;
  OutDir dir(a.out);
  dir.write("sections.csv", sections_csv(*rec));
  dir.write("mesh.stl", scan::format_stl_binary(*mesh));
  dir.write("mesh.ply", scan::format_ply_binary(*mesh));
  dir.write("segments.png", plot_segments_png(*rec, shown));
  dir.write("profile.png", plot_profile_png(*rec, shown));
  dir.write("stack.png", plot_stack_png(*rec));
  dir.write("report.md", report_markdown({*rec, plane, *axis, *mesh, check, volume, scan::stack_span(stack), shown}));
  dir.commit();
  nlohmann::json per = nlohmann::json::array();
  for (const auto& s : rec->sections) {
    per.push_back({{"offset_mm", s.offset_mm},
                   {"views", s.views.size()},
                   {"harmonics", s.profile.efd.harmonics()},
                   {"noise_mm", s.profile.noise_mm},
                   {"residual_rms_mm", s.profile.residual_rms_mm},
                   {"area_mm2", s.profile.area_mm2}});
  }
  print_json({{"out", a.out},
              {"sections", per},
              {"triangles", mesh->triangles.size()},
              {"watertight", check.watertight()},
              {"volume_mm3", volume},
              {"axis_drift_mm", rec->axis_drift_mm}});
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

  auto r = std::make_shared<ReconstructArgs>();
  CLI::App* cr = cmd->add_subcommand("reconstruct", "Profiles, stacked sections, mesh and report from a scan's images");
  cr->add_option("--plane", r->plane, "plane YAML from calibrate-plane")->required();
  cr->add_option("--axis", r->axis, "axis YAML from calibrate-axis")->required();
  cr->add_option("--plan", r->plan, "PLAN.csv: image,offset_mm,angle_deg")->required();
  cr->add_option("--out", r->out, "output folder (must not exist or be empty; appears whole)")->required();
  cr->add_option("--ring-points", r->ring_points, "mesh points per section")->capture_default_str()->check(CLI::Range(16, 20000));
  cr->add_option("images", r->images, "the scan's images, one per plan row")->required();
  cr->callback([r, &ctx] { run_reconstruct(*r, ctx); });

}

}  // namespace cdpr::cli
