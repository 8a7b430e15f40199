// `cdpr kinematics --config FILE ik X Y | fk L1 L2 L3 L4`: the robot model from the shell.
#include <cmath>
#include <string>
#include <vector>

#include "command.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/robot/tensions.hpp"
#include "cdpr/robot/workspace.hpp"

namespace cdpr::cli {

namespace {

struct KinematicsArgs {
  std::string config = "config/default.yaml";
  std::vector<double> pose;
  std::vector<double> lengths;
  double consistency_mm = 0.05;
};

nlohmann::json vec(const auto& v, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

nlohmann::json pose_report(const RobotModel& model, const Eigen::Vector2d& p) {
  const CableLengths l = model.lengths_mm(p);
  const WorkspaceCheck w = check_pose_geometry(model, p);
  const TensionResult t = distribute_tensions(model, p);
  std::vector<double> spm;
  for (int i = 0; i < kCables; ++i) spm.push_back(model.steps_per_mm(i));
  const MotorSteps s = model.steps_for_lengths(l);
  return {{"pose_mm", vec(p, 2)},
          {"lengths_mm", vec(l, kCables)},
          {"steps", vec(s, kCables)},
          {"steps_per_mm", spm},
          {"workspace", {{"ok", w.ok}, {"reason", w.ok ? nlohmann::json() : nlohmann::json(w.reason)}}},
          {"tensions", {{"feasible", t.feasible},
                        {"tensions_N", vec(t.tensions_N, kCables)},
                        {"reason", t.feasible ? nlohmann::json() : nlohmann::json(t.reason)}}}};
}

RobotModel load_model(const std::string& path) {
  const Config cfg = load_config(path);
  auto model = RobotModel::create(cfg.robot, cfg.drives);
  if (!model) throw UsageError(path + ": " + model.error().message);
  return *model;
}

}  // namespace

void add_kinematics_command(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<KinematicsArgs>();
  CLI::App* cmd = app.add_subcommand("kinematics", "Inverse and forward kinematics of the configured robot");
  cmd->add_option("--config", args->config, "config file")->capture_default_str();
  cmd->require_subcommand(1);

  CLI::App* ik = cmd->add_subcommand("ik", "pose X Y (mm) -> cable lengths, steps, workspace and tensions");
  ik->add_option("pose", args->pose, "X Y in mm")->expected(2)->required();
  ik->callback([args, &ctx] {
    const RobotModel model = load_model(args->config);
    const Eigen::Vector2d p(args->pose[0], args->pose[1]);
    if (!p.allFinite()) throw UsageError("pose must be finite numbers");
    print_json(pose_report(model, p));
    ctx.exit_code = 0;
  });

  CLI::App* fk = cmd->add_subcommand("fk", "cable lengths L1..L4 (mm) -> pose, residual and tensions");
  fk->add_option("lengths", args->lengths, "L1 L2 L3 L4 in mm")->expected(4)->required();
  fk->add_option("--consistency-mm", args->consistency_mm,
                 "largest residual (mm) for the lengths to count as consistent")
      ->capture_default_str();
  fk->callback([args, &ctx] {
    const RobotModel model = load_model(args->config);
    CableLengths l;
    for (int i = 0; i < kCables; ++i) l[i] = args->lengths[i];
    if (!l.allFinite()) throw UsageError("lengths must be finite numbers");
    const ForwardResult f = model.forward(l);
    nlohmann::json j = pose_report(model, f.pose_mm);
    j["given_lengths_mm"] = vec(l, kCables);
    j["residual_mm"] = vec(f.residual_mm, kCables);
    j["residual_rms_mm"] = f.residual_rms_mm;
    j["residual_max_mm"] = f.residual_max_mm;
    j["converged"] = f.converged;
    j["iterations"] = f.iterations;
    j["consistent"] = f.converged && f.residual_max_mm <= args->consistency_mm;
    print_json(j);
    ctx.exit_code = 0;
  });
}

}  // namespace cdpr::cli
