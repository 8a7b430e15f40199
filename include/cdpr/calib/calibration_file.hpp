// Writing calibration results: the geometry calibration YAML (the `robot:` and `drives:` keys
// of the main config, so `calibration_file:` overrides them; `sigma:` with the same keys; `fit:`)
// and the atomic file replacement every result file goes through. Edge code; any thread.
#pragma once

#include <string>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::calib {

/// The calibration file text. Fails when there is no covariance (never writes NaN or guesses).
Result<std::string> format_calibration_yaml(const GeometryCalibration& c);

/// Replaces `path` with `contents` atomically: a temporary file in the same folder, fsync,
/// rename, fsync of the folder. On any failure the old file is left untouched.
Result<void> write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace cdpr::calib
