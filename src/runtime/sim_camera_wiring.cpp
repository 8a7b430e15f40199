#include "sim_camera_wiring.hpp"

#include "cdpr/runtime/sim_camera_source.hpp"

namespace cdpr::runtime {

Result<std::unique_ptr<io::FrameSource>> make_sim_camera_source(Daemon::Impl& d) {
  // The camera sees the simulated robot where it really is: the simulated board's motor
  // positions through the hidden true geometry (SimRobot), sampled at each frame's exposure.
  // Rendered on its own thread and handed over as JPEG: the vision stage decodes it like a
  // webcam's MJPEG frame, only the tracking windows when it can.
  auto source = SimCameraSource::create(d.cfg, [&d] { return sim_true_pose(d); }, true, true, d.sim_start_ns);
  if (!source) return fail(source.error().message);
  return std::unique_ptr<io::FrameSource>(std::move(*source));
}

}  // namespace cdpr::runtime
