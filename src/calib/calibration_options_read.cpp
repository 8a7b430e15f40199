#include "cdpr/calib/calibration_options.hpp"

#include "cdpr/core/yaml_reader.hpp"

namespace cdpr {

void parse_calibration_section(YamlMap& m, CalibrationConfig& out) {
  if (m.read("mode", out.mode)) {
    const std::string& s = out.mode;
    if (s != "auto" && s != "camera" && s != "steps_only") {
      m.fail("mode", "expected one of auto, camera, steps_only; got '" + s + "'");
    }
  }
  m.read("camera_sigma_mm", out.camera_sigma_mm, Range{1e-6, 1000});
  m.read("cable_sigma_mm", out.cable_sigma_mm, Range{1e-6, 1000});
  if (m.read("cable_model", out.cable_model)) {
    if (out.cable_model != "rigid" && out.cable_model != "spring") {
      m.fail("cable_model", "expected one of rigid, spring; got '" + out.cable_model + "'");
    }
  }
  m.read("cable_stiffness_N_per_mm", out.cable_stiffness_N_per_mm, Range{1e-3, 1e9});
  m.read("robust_loss_scale", out.robust_loss_scale, Range{0.1, 1000});
  m.read("outlier_threshold_sigma", out.outlier_threshold_sigma, Range{1, 1e6});
  m.read("fit_pulley_radius", out.fit_pulley_radius);
  m.read("max_iterations", out.max_iterations, Range{1, 100000});
  m.read("min_samples", out.min_samples, Range{1, 1000000});
  m.read("min_spread_fraction", out.min_spread_fraction, Range{0, 1});
  m.read("max_rms_mm", out.max_rms_mm, Range{1e-6, 1e4});
  m.read("max_residual_mm", out.max_residual_mm, Range{1e-6, 1e4});
  m.read("max_rejected_fraction", out.max_rejected_fraction, Range{0, 1});
  m.read("plan_grid_mm", out.plan_grid_mm, Range{1, 1000});
  if (m.read("self_calibration", out.self_calibration)) {
    if (out.self_calibration != "report" && out.self_calibration != "apply") {
      m.fail("self_calibration", "expected one of report, apply; got '" + out.self_calibration + "'");
    }
  }
  if (out.max_residual_mm < out.max_rms_mm) {
    m.fail(m.has("max_residual_mm") ? "max_residual_mm" : "max_rms_mm",
           "max_residual_mm must be at least max_rms_mm");
  }
  m.finish();
}

}  // namespace cdpr
