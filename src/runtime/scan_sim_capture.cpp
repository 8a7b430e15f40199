#include "cdpr/runtime/scan_worker.hpp"
#include "cdpr/sim/scan_render.hpp"

namespace cdpr::runtime {

ScanCaptureFn sim_scan_capture(const ScanConfig& cfg, std::function<Eigen::Vector2d()> true_pose_mm,
                               std::function<double()> true_angle_deg) {
  sim::ScanScene scene;
  scene.solid.kind = cfg.sim_solid == "cylinder" ? sim::ScanSolid::Kind::cylinder : sim::ScanSolid::Kind::connector;
  // The sensor of the documented noisy scans (docs/scanning.md): noise, speckle and blur.
  scene.effects.read_noise_dn = 1.5;
  scene.effects.speckle = 0.15;
  scene.effects.blur_px = 0.5;
  scene.axis_mm = cfg.sim_axis_mm;
  return [cfg, scene, pose = std::move(true_pose_mm), angle = std::move(true_angle_deg)](const ScanRequest& at) mutable
         -> Result<ScanImage> {
    const Eigen::Vector2d p = pose();
    sim::ScanView view;
    view.offset_mm = cfg.offset_at(p);
    view.angle_deg = angle();
    // The head off the axis line by l (left of the axis direction) moves its laser plane by l
    // along scan.lateral_in_plane: the axis appears displaced by -l that way.
    sim::ScanScene s = scene;
    s.axis_mm -= cfg.lateral_at(p) * cfg.lateral_in_plane;
    auto f = sim::render_scan(s, view, static_cast<std::uint64_t>(at.index) + 1);
    if (!f) return fail("scan.capture sim: " + f.error().message);
    ScanImage img;
    img.width = f->width;
    img.height = f->height;
    img.gray = std::move(f->gray);
    img.true_offset_mm = view.offset_mm;
    img.true_lateral_mm = cfg.lateral_at(p);
    img.true_angle_deg = view.angle_deg;
    return img;
  };
}

}  // namespace cdpr::runtime
