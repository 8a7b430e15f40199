// Writing calibration results: the geometry calibration YAML (the `robot:` and `drives:` keys
// of the main config, so `calibration_file:` overrides them; `sigma:` with the same keys; `fit:`).
// Written with core/atomic_file.hpp. Pure text; any thread.
#pragma once

#include <string>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::calib {

/// The calibration file text. Fails when there is no covariance (never writes NaN or guesses).
Result<std::string> format_calibration_yaml(const GeometryCalibration& c);

}  // namespace cdpr::calib
