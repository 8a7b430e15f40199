// Inputs shared by the `cdpr scan` subcommands: grey images, the plane file, and images matched
// to the rows of a plan (every image in the plan, every plan row given an image).
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "command.hpp"
#include "cdpr/core/image.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/scan/plane_calibration.hpp"

namespace cdpr::cli {

struct GrayImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> px;
  PlaneView view() const { return {px.data(), width, height, width}; }
};

std::string read_text_file(const std::string& path);
/// Reads an image as 8-bit grey (UsageError when unreadable).
GrayImage read_gray(const std::string& path);
scan::PlaneCalibration read_plane(const std::string& path);

struct PlannedImage {
  std::string path;
  scan::PlanEntry entry;
};
/// Pairs the images with the plan's rows by file name, in plan order (UsageError on a mismatch).
std::vector<PlannedImage> match_plan(const std::string& plan_path, const std::vector<std::string>& images);

}  // namespace cdpr::cli
