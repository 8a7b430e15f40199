// Reads the camera file `cdpr calibrate camera` writes (OpenCV FileStorage YAML or XML:
// camera_matrix, distortion_coefficients, image_width, image_height) into the detector's
// intrinsics. Start-up code (reads a file); any thread.
#pragma once

#include <string>

#include "cdpr/core/result.hpp"
#include "cdpr/vision/camera_intrinsics.hpp"

namespace cdpr::calib {

/// A missing file, missing key or bad value is an error naming the file. Thin-prism and tilt
/// coefficients (more than 8) are refused.
Result<vision::CameraIntrinsics> load_camera_intrinsics(const std::string& path);

}  // namespace cdpr::calib
