// The simulated camera of sim mode: the simulated robot's true pose, rendered (sim/SimCamera)
// and decoded like a webcam's MJPEG frame. Start-up code.
#pragma once

#include <memory>

#include "cdpr/core/result.hpp"
#include "cdpr/io/frame_source.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

Result<std::unique_ptr<io::FrameSource>> make_sim_camera_source(Daemon::Impl& d);

}  // namespace cdpr::runtime
