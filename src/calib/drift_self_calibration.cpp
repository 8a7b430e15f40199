// Self-calibration from the drift monitor (see the header).
#include "cdpr/calib/drift_self_calibration.hpp"

#include <cmath>
#include <cstdio>

namespace cdpr::calib {

Result<RobotModel> with_parameter_change(const RobotModel& m, int first_parameter, const Eigen::Vector2d& change,
                                         int dimension) {
  RobotConfig robot = m.robot();
  DrivesConfig drives = m.drives();
  if (!drives.effective_diameter_mm) return fail("the model has no effective drum diameters");
  std::array<double, kCables> l0{};
  for (int i = 0; i < kCables; ++i) l0[static_cast<std::size_t>(i)] = m.length_at_zero_steps_mm()[i];
  for (int c = 0; c < dimension; ++c) {
    const int j = first_parameter + c;
    const double h = change[c];
    if (j < 0 || j >= kDriftFirstCamera) return fail("parameter " + std::to_string(j) + " is not the robot model's");
    if (j < kDriftFirstDiameter) {
      l0[static_cast<std::size_t>(j)] += h;
    } else if (j < kDriftFirstAnchor) {
      (*drives.effective_diameter_mm)[static_cast<std::size_t>(j - kDriftFirstDiameter)] *= 1.0 + h / 100.0;
    } else {
      const int a = (j - kDriftFirstAnchor) / 2;
      robot.anchors_mm[static_cast<std::size_t>(a)][(j - kDriftFirstAnchor) % 2] += h;
    }
  }
  // The zero lengths are given explicitly: otherwise they follow the home pose, and moving an
  // anchor would also change them.
  drives.length_at_zero_steps_mm = l0;
  return RobotModel::create(robot, drives);
}

SelfCalibration self_calibration(const DriftMonitor& monitor, const SelfCalibrationOptions& options) {
  SelfCalibration out;
  const DriftReport& r = monitor.report();
  if (r.verdict == DriftVerdict::fine || r.named.empty()) {
    out.message = "nothing to correct: the drift monitor finds no change";
    return out;
  }
  // A zero length, the opposite cable's, an anchor along the cable and the camera move the
  // measured pose almost alike where the robot works: the best robot parameter is taken when it
  // explains the change nearly as well as the camera (the camera is measured against the fixed
  // landmarks, so a camera that moved shows as a change only until their next refit).
  const DriftParameter* robot_best = nullptr;
  for (const DriftParameter& p : r.named) {
    if (p.first_parameter < kDriftFirstCamera) {
      robot_best = &p;
      break;
    }
  }
  const DriftParameter& top = r.named.front();
  const bool robot_explains = robot_best != nullptr &&
                              robot_best->score * robot_best->score >= options.min_explained_fraction * top.score * top.score;
  if (!robot_explains) {
    out.changed = top;
    out.message = "the camera moved, not the robot: " + top.name + "; refit the fixed landmarks or recalibrate";
    return out;
  }
  out.changed = *robot_best;
  const DriftParameter& d = out.changed;
  // Judged on its largest component (the other of a pair may be near zero).
  const int c = d.dimension == 2 && std::abs(d.change.y()) > std::abs(d.change.x()) ? 1 : 0;
  const double size = std::abs(d.change[c]);
  const double limit = d.first_parameter < kDriftFirstDiameter  ? options.max_length_change_mm
                       : d.first_parameter < kDriftFirstAnchor ? options.max_diameter_change_percent
                                                               : options.max_anchor_change_mm;
  char buf[200];
  if (!(d.sigma[c] <= options.max_relative_sigma * size) || size > limit) {
    std::snprintf(buf, sizeof buf, "%s %+.3f +- %.3f %s: %s; recalibrate", d.name.c_str(), d.change[c], d.sigma[c],
                  d.unit.c_str(), size > limit ? "more than a self-calibration may change" : "not determined well enough");
    out.message = buf;
    return out;
  }
  auto model = with_parameter_change(monitor.model(), d.first_parameter, d.change, d.dimension);
  if (!model) {
    out.message = "self-calibration: " + model.error().message;
    return out;
  }
  out.model.emplace(std::move(*model));
  out.usable = true;
  if (d.dimension == 1) {
    std::snprintf(buf, sizeof buf, "self-calibration: %s %+.3f +- %.3f %s", d.name.c_str(), d.change.x(), d.sigma.x(),
                  d.unit.c_str());
  } else {
    std::snprintf(buf, sizeof buf, "self-calibration: %s (%+.3f, %+.3f) +- (%.3f, %.3f) %s", d.name.c_str(),
                  d.change.x(), d.change.y(), d.sigma.x(), d.sigma.y(), d.unit.c_str());
  }
  out.message = buf;
  return out;
}

GeometryCalibration as_geometry_calibration(const SelfCalibration& self, const std::optional<GeometrySigma>& previous) {
  GeometryCalibration g;
  if (!self.usable || !self.model) {
    g.message = self.message;
    g.reasons.push_back(self.message);
    return g;
  }
  const RobotModel& m = *self.model;
  g.usable = true;
  g.mode = "self-calibration";
  g.message = self.message;
  g.robot = m.robot();
  g.drives = m.drives();
  std::array<double, kCables> l0{};
  for (int i = 0; i < kCables; ++i) l0[static_cast<std::size_t>(i)] = m.length_at_zero_steps_mm()[i];
  g.drives.length_at_zero_steps_mm = l0;
  GeometrySigma sigma = previous.value_or(GeometrySigma{});
  const DriftParameter& d = self.changed;
  for (int c = 0; c < d.dimension; ++c) {
    const int j = d.first_parameter + c;
    if (j < kDriftFirstDiameter) {
      sigma.length_at_zero_steps_mm[static_cast<std::size_t>(j)] = d.sigma[c];
    } else if (j < kDriftFirstAnchor) {
      const auto k = static_cast<std::size_t>(j - kDriftFirstDiameter);
      sigma.effective_diameter_mm[k] = (*g.drives.effective_diameter_mm)[k] * d.sigma[c] / 100.0;
    } else {
      sigma.anchors_mm[static_cast<std::size_t>((j - kDriftFirstAnchor) / 2)][(j - kDriftFirstAnchor) % 2] = d.sigma[c];
    }
  }
  g.sigma = sigma;
  g.termination = "drift monitor";
  return g;
}

}  // namespace cdpr::calib
