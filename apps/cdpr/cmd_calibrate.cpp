// `cdpr calibrate camera|geometry|plan`: camera intrinsics from chessboard photos, the robot's
// geometry from recorded samples (Ceres), and where to record those samples.
#include <cmath>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/calib/calibration_file.hpp"
#include "cdpr/calib/camera_calibration.hpp"
#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/samples.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::cli {

namespace {

struct CameraArgs {
  std::string board = "9x6";
  double square_mm = 25.0;
  bool fix_aspect = false;
  int distortion = 5;
  double max_view_error_px = 1.0;
  std::string out;
  std::vector<std::string> images;
};

struct GeometryArgs {
  std::string config = "config/default.yaml";
  std::string samples;
  std::string out;
  bool force = false;
};

struct PlanArgs {
  std::string config = "config/default.yaml";
  int count = 30;
  std::string mode;
};

nlohmann::json points(const std::array<Eigen::Vector2d, kCables>& a) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& p : a) j.push_back({p.x(), p.y()});
  return j;
}

void run_camera(const CameraArgs& a, Context& ctx) {
  calib::CameraCalibrationOptions o;
  const auto x = a.board.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    std::size_t used = 0;
    o.board_cols = std::stoi(a.board.substr(0, x), &used);
    if (used != x) throw std::invalid_argument("cols");
    const std::string rows = a.board.substr(x + 1);
    o.board_rows = std::stoi(rows, &used);
    if (used != rows.size()) throw std::invalid_argument("rows");
  } catch (const std::exception&) {
    throw UsageError("--board: expected COLSxROWS inner corners (e.g. 9x6), got '" + a.board + "'");
  }
  o.square_mm = a.square_mm;
  o.fix_aspect_ratio = a.fix_aspect;
  o.distortion_coefficients = a.distortion;
  o.max_view_error_px = a.max_view_error_px;
  auto cal = calib::calibrate_camera(a.images, o);
  if (!cal) throw UsageError(cal.error().message);
  if (auto w = write_file_atomically(a.out, calib::format_camera_yaml(*cal)); !w) {
    throw UsageError(w.error().message);
  }
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : cal->views) {
    // A view left out is not an error (the rest calibrate), but the user should know which and why.
    if (!v.used) std::cerr << "cdpr: " << v.image << ": skipped: " << v.note << "\n";
    views.push_back({{"image", v.image}, {"found", v.found}, {"used", v.used}, {"error_px", v.error_px},
                     {"note", v.note.empty() ? nlohmann::json() : nlohmann::json(v.note)}});
  }
  print_json({{"out", a.out},
              {"image_width", cal->image_width},
              {"image_height", cal->image_height},
              {"camera_matrix", cal->camera_matrix},
              {"distortion_coefficients", cal->distortion},
              {"avg_reprojection_error", cal->avg_reprojection_error_px},
              {"views", views}});
  ctx.exit_code = 0;
}

void run_geometry(const GeometryArgs& a, Context& ctx) {
  const Config cfg = load_config(a.config);
  auto samples = calib::read_samples_csv(a.samples);
  if (!samples) throw UsageError(samples.error().message);
  auto cal = calib::calibrate_geometry(cfg.robot, cfg.drives, cfg.calibration, *samples);
  if (!cal) throw UsageError(a.samples + ": " + cal.error().message);
  nlohmann::json j = {{"usable", cal->usable},
                      {"message", cal->message},
                      {"reasons", cal->reasons},
                      {"mode", cal->mode},
                      {"anchors_mm", points(cal->robot.anchors_mm)},
                      {"effective_diameter_mm", *cal->drives.effective_diameter_mm},
                      {"length_at_zero_steps_mm", *cal->drives.length_at_zero_steps_mm},
                      {"rms_mm", cal->rms_mm},
                      {"max_residual_mm", cal->max_residual_mm},
                      {"rejected_rows", cal->rejected_rows},
                      {"samples", cal->samples},
                      {"total_samples", cal->total_samples},
                      {"termination", cal->termination},
                      {"undetermined", cal->undetermined}};
  if (cal->sigma) {
    j["sigma"] = {{"anchors_mm", points(cal->sigma->anchors_mm)},
                  {"effective_diameter_mm", cal->sigma->effective_diameter_mm},
                  {"length_at_zero_steps_mm", cal->sigma->length_at_zero_steps_mm}};
  }
  if (cfg.calibration.fit_pulley_radius) j["pulley_radius_mm"] = cal->robot.pulley_radius_mm;
  j["out"] = nullptr;
  if (cal->usable || a.force) {
    auto text = calib::format_calibration_yaml(*cal);
    if (text) {
      if (auto w = write_file_atomically(a.out, *text); !w) throw UsageError(w.error().message);
      j["out"] = a.out;
    } else {
      j["write_error"] = text.error().message;
    }
  }
  print_json(j);
  // Valid input that fails a quality gate: a result, not bad input (exit 1, nothing written).
  ctx.exit_code = j["out"].is_null() ? 1 : 0;
  if (j["out"].is_null()) std::cerr << "cdpr: " << cal->message << "; nothing written to " << a.out << "\n";
}

void run_plan(const PlanArgs& a, Context& ctx) {
  const Config cfg = load_config(a.config);
  auto model = RobotModel::create(cfg.robot, cfg.drives);
  if (!model) throw UsageError(a.config + ": " + model.error().message);
  std::string mode = a.mode.empty() ? cfg.calibration.mode : a.mode;
  if (mode != "auto" && mode != "camera" && mode != "steps_only") {
    throw UsageError("--mode: expected camera or steps_only, got '" + mode + "'");
  }
  const bool steps_only = mode == "steps_only";
  auto poses = calib::plan_calibration_poses(*model, cfg.calibration, a.count, steps_only);
  if (!poses) throw UsageError(poses.error().message);
  for (const auto& q : *poses) {
    print_json({{"pose_mm", {q.x(), q.y()}}, {"steps", model->steps_for_pose(q)}});
  }
  ctx.exit_code = 0;
}

}  // namespace

void add_calibrate_command(CLI::App& app, Context& ctx) {
  CLI::App* cmd = app.add_subcommand("calibrate", "Calibrate the camera intrinsics or the robot geometry");
  cmd->require_subcommand(1);

  auto cam = std::make_shared<CameraArgs>();
  CLI::App* c = cmd->add_subcommand("camera", "Camera intrinsics from chessboard photos (OpenCV YAML out)");
  c->add_option("--board", cam->board, "inner corners COLSxROWS")->capture_default_str();
  c->add_option("--square-mm", cam->square_mm, "chessboard square size, mm")->capture_default_str();
  c->add_flag("--fix-aspect-ratio", cam->fix_aspect, "estimate one focal length (fx = fy)");
  c->add_option("--distortion", cam->distortion, "distortion coefficients: 5 or 8")->capture_default_str();
  c->add_option("--max-view-error-px", cam->max_view_error_px, "leave out views above this RMS error, px")
      ->capture_default_str();
  c->add_option("--out", cam->out, "output YAML (written atomically)")->required();
  c->add_option("images", cam->images, "chessboard images")->required();
  c->callback([cam, &ctx] { run_camera(*cam, ctx); });

  auto geo = std::make_shared<GeometryArgs>();
  CLI::App* g = cmd->add_subcommand("geometry", "Robot geometry from a samples CSV (steps, camera positions)");
  g->add_option("--config", geo->config, "config file")->capture_default_str();
  g->add_option("--samples", geo->samples, "CSV: steps_1,steps_2,steps_3,steps_4,x_mm,y_mm")->required();
  g->add_option("--out", geo->out, "calibration YAML (written atomically, only when usable)")->required();
  g->add_flag("--force", geo->force, "write the file even when a quality gate fails (fit.usable: false)");
  g->callback([geo, &ctx] { run_geometry(*geo, ctx); });

  auto plan = std::make_shared<PlanArgs>();
  CLI::App* p = cmd->add_subcommand("plan", "Print N well-conditioned calibration poses (greedy D-optimal)");
  p->add_option("--config", plan->config, "config file")->capture_default_str();
  p->add_option("--count", plan->count, "number of poses")->capture_default_str()->check(CLI::Range(1, 100000));
  p->add_option("--mode", plan->mode, "camera | steps_only (default: calibration.mode)");
  p->callback([plan, &ctx] { run_plan(*plan, ctx); });
}

}  // namespace cdpr::cli
