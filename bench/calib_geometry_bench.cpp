// Geometry calibration solve for 100 samples (camera mode, 10 % outliers, the full pipeline:
// three robust/plain stages, rejection, rank check and covariance). The production path
// (automatic differentiation, poses eliminated by the Schur complement) against two baselines
// on the identical problem: the same solver with numeric (central) differentiation, and
// automatic differentiation with one dense QR system instead of the Schur elimination.
#include <benchmark/benchmark.h>

#include <random>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/calib/pose_planner.hpp"
#include "cdpr/calib/synthetic_samples.hpp"
#include "cdpr/config/config.hpp"

namespace {

using namespace cdpr;
using namespace cdpr::calib;

struct Problem {
  Config nominal;
  CalibrationConfig cal;
  std::vector<CalibrationSample> samples;
};

const Problem& problem() {
  static const Problem p = [] {
    Problem out;
    out.nominal = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
    const RobotModel nominal = *RobotModel::create(out.nominal.robot, out.nominal.drives);
    // The true robot: anchors up to 10 mm off, drums 2 % off, powered up away from home.
    RobotConfig robot = out.nominal.robot;
    DrivesConfig drives = out.nominal.drives;
    std::mt19937_64 rng(1234);
    std::uniform_real_distribution<double> off(-10, 10);
    for (auto& a : robot.anchors_mm) a += Eigen::Vector2d(off(rng), off(rng));
    drives.effective_diameter_mm = std::array<double, kCables>{69.5 * 1.02, 69.5 * 0.98, 69.5 * 1.02, 69.5 * 1.02};
    const RobotModel at_home = *RobotModel::create(robot, drives);
    const CableLengths l0 = at_home.lengths_mm(Eigen::Vector2d(300, 600));
    drives.length_at_zero_steps_mm = std::array<double, kCables>{l0[0], l0[1], l0[2], l0[3]};
    const RobotModel truth = *RobotModel::create(robot, drives);
    out.cal.camera_sigma_mm = 0.1;
    out.cal.cable_sigma_mm = 0.3 / nominal.steps_per_mm(0);
    const auto poses = *plan_calibration_poses(nominal, out.cal, 100, false);
    SyntheticOptions so;
    so.outlier_fraction = 0.1;
    so.seed = 99;
    out.samples = make_synthetic_samples(truth, poses, so).samples;
    return out;
  }();
  return p;
}

void run(benchmark::State& state, const GeometrySolveOptions& o) {
  const Problem& p = problem();
  bool usable = true;
  for (auto _ : state) {
    auto r = calibrate_geometry(p.nominal.robot, p.nominal.drives, p.cal, p.samples, o);
    usable = usable && r.has_value() && r->usable;
    benchmark::DoNotOptimize(r);
  }
  if (!usable) state.SkipWithError("calibration not usable");
  state.counters["samples"] = static_cast<double>(p.samples.size());
}

void BM_GeometrySolve_AutodiffSchur(benchmark::State& state) { run(state, {}); }

void BM_GeometrySolve_NumericDiff_Baseline(benchmark::State& state) {
  GeometrySolveOptions o;
  o.differentiation = GeometrySolveOptions::Differentiation::numeric;
  run(state, o);
}

void BM_GeometrySolve_DenseQR_Baseline(benchmark::State& state) {
  GeometrySolveOptions o;
  o.linear_solver = GeometrySolveOptions::LinearSolver::dense_qr;
  run(state, o);
}

BENCHMARK(BM_GeometrySolve_AutodiffSchur)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GeometrySolve_NumericDiff_Baseline)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GeometrySolve_DenseQR_Baseline)->Unit(benchmark::kMillisecond);

}  // namespace
