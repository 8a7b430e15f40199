// `cdpr detect [--config FILE] [--overlay OUT.png] IMAGE...`: landmarks and the effector position
// of image files as JSON Lines (DESIGN.md contract). JPEG files go through the daemon's decoder
// (native YCbCr planes, the camera's fast path); other formats through BGR (io/image_file.hpp). A
// file that cannot be measured gets a one-line reason and the batch goes on (exit 2 at the end).
// `--truth TRUTH.jsonl` evaluates a recorded frame set instead and prints the accuracy table
// (Markdown).
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command.hpp"
#include "cdpr/calib/camera_file.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/eval/frame_eval.hpp"
#include "cdpr/io/image_file.hpp"
#include "cdpr/vision/detector.hpp"

namespace cdpr::cli {

namespace {

using namespace cdpr::vision;

struct DetectArgs {
  std::string config;
  std::string overlay;
  std::string truth;
  std::vector<std::string> images;
};

nlohmann::json xy(Point2 p) { return nlohmann::json::array({p.x, p.y}); }

nlohmann::json to_json(const std::string& image, const DetectionResult& r, double time_ms) {
  nlohmann::json lms = nlohmann::json::array();
  for (const auto& l : r.landmarks) {
    nlohmann::json c = nlohmann::json::array();
    for (const auto& p : l.corners_px) c.push_back(xy(p));
    // Fit quality per side (top, right, bottom, left): which landmark is weak, and why.
    const auto& rms = l.edge_rms_px;
    lms.push_back({{"name", std::string(l.name)},
                   {"size_mm", l.size_mm},
                   {"center_px", xy(l.center_px)},
                   {"corners_px", c},
                   {"measured_size_mm", l.measured_size_mm},
                   {"quality",
                    {{"edge_rms_px", nlohmann::json::array({rms[0], rms[1], rms[2], rms[3]})},
                     {"profiles_per_side", l.profiles_per_side},
                     {"luma_profiles_per_side", l.luma_profiles_per_side}}}});
  }
  nlohmann::json eff = nullptr;
  if (r.has_effector) {
    eff = {{"center_px", xy(r.effector.center_px)},
           {"position_mm", xy(r.effector.position_mm)},
           {"sigma_mm", xy(r.effector.sigma_mm)}};
  }
  return {{"image", image},
          {"ok", r.ok},
          {"error", r.ok ? nlohmann::json(nullptr) : nlohmann::json(r.error)},
          {"landmarks", lms},
          {"effector", eff},
          {"mode", std::string(r.mode)},
          {"time_ms", time_ms}};
}

// OUT.png for one image; OUT_<i>.png (index before the extension) for several.
std::string overlay_path(const std::string& out, std::size_t i, std::size_t n) {
  if (n == 1) return out;
  const auto dot = out.find_last_of('.');
  const auto slash = out.find_last_of('/');
  const std::string idx = "_" + std::to_string(i);
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return out + idx;
  return out.substr(0, dot) + idx + out.substr(dot);
}

void draw_overlay(cv::Mat& img, const DetectionResult& r) {
  constexpr int kShift = 4;  // sub-pixel drawing, 1/16 px
  auto P = [](Point2 p) { return cv::Point(static_cast<int>(std::lround(p.x * 16)), static_cast<int>(std::lround(p.y * 16))); };
  const double fs = std::max(0.5, img.rows / 1400.0);
  for (const auto& l : r.landmarks) {
    const cv::Scalar col = l.fixed ? cv::Scalar(255, 255, 0) : cv::Scalar(0, 255, 255);
    std::vector<cv::Point> poly;
    for (const auto& c : l.corners_px) poly.push_back(P(c));
    cv::polylines(img, poly, true, col, 1, cv::LINE_AA, kShift);
    for (const auto& c : l.corners_px) cv::circle(img, P(c), 3 * 16, cv::Scalar(255, 0, 255), 1, cv::LINE_AA, kShift);
    cv::drawMarker(img, cv::Point(static_cast<int>(l.center_px.x), static_cast<int>(l.center_px.y)), col, cv::MARKER_CROSS, 12, 1);
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s %.2f mm", std::string(l.name).c_str(), l.measured_size_mm);
    const Point2 tl = l.corners_px[0];
    cv::putText(img, buf, cv::Point(static_cast<int>(tl.x), static_cast<int>(tl.y) - 8), cv::FONT_HERSHEY_SIMPLEX, fs, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(img, buf, cv::Point(static_cast<int>(tl.x), static_cast<int>(tl.y) - 8), cv::FONT_HERSHEY_SIMPLEX, fs, col, 1, cv::LINE_AA);
  }
  char buf[192];
  if (r.has_effector) {
    std::snprintf(buf, sizeof buf, "effector (%.2f, %.2f) mm +- (%.2f, %.2f)  mode %s", r.effector.position_mm.x,
                  r.effector.position_mm.y, r.effector.sigma_mm.x, r.effector.sigma_mm.y, std::string(r.mode).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "no effector: %s", r.error.c_str());
  }
  const cv::Point at(20, img.rows - 20);  // bottom left: the upper pulleys sit at the top
  cv::putText(img, buf, at, cv::FONT_HERSHEY_SIMPLEX, fs * 1.2, cv::Scalar(0, 0, 0), 4, cv::LINE_AA);
  cv::putText(img, buf, at, cv::FONT_HERSHEY_SIMPLEX, fs * 1.2, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

void run_detect(const DetectArgs& a, Context& ctx) {
  if (!a.truth.empty()) {
    auto stats = eval::evaluate_frame_set(a.truth);
    if (!stats) throw UsageError(stats.error().message);
    std::fputs(eval::markdown_table(*stats).c_str(), stdout);
    ctx.exit_code = 0;
    return;
  }
  if (a.images.empty()) throw UsageError("detect: give at least one IMAGE (or --truth TRUTH.jsonl)");
  VisionConfig vcfg;
  std::optional<CameraIntrinsics> cam;
  if (!a.config.empty()) {
    const Config cfg = load_config(a.config);
    vcfg = cfg.vision;
    if (!cfg.camera.intrinsics_file.empty()) {
      auto c = calib::load_camera_intrinsics(cfg.camera.intrinsics_file);
      if (!c) throw UsageError(c.error().message);
      cam = *c;
    }
  }
  auto det = LandmarkDetector::create(vcfg, cam);
  if (!det) throw UsageError((a.config.empty() ? std::string("config") : a.config) + ": " + det.error().message);
  bool unreadable = false;
  io::ImageFile input;
  for (std::size_t i = 0; i < a.images.size(); ++i) {
    const std::string& path = a.images[i];
    det->reset_tracking();  // files are independent frames
    // One bad file is reported (stderr and its JSON line) and the batch goes on; exit 2 at the end.
    Result<void> loaded = fail(path + ": not read");
    try {
      loaded = input.load(path, !a.overlay.empty());
    } catch (const std::exception& e) {  // OpenCV or allocation failure inside a decoder
      loaded = fail(path + ": " + e.what());
    }
    if (!loaded) {
      const std::string& bad = loaded.error().message;
      std::fprintf(stderr, "cdpr: %s\n", bad.c_str());
      print_json({{"image", path}, {"ok", false}, {"error", bad}, {"landmarks", nlohmann::json::array()},
                  {"effector", nullptr}, {"mode", std::string(det->mode())}, {"time_ms", 0}});
      unreadable = true;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const DetectionResult& r = input.has_planes() ? det->detect(input.planes()) : det->detect_bgr(input.bgr_view());
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    print_json(to_json(path, r, ms));
    if (!a.overlay.empty()) {
      cv::Mat out = input.bgr().clone();
      draw_overlay(out, r);
      const std::string op = overlay_path(a.overlay, i, a.images.size());
      bool written = false;
      try {
        written = cv::imwrite(op, out);
      } catch (const cv::Exception&) {
      }
      if (!written) throw UsageError(op + ": cannot write the overlay");
    }
  }
  ctx.exit_code = unreadable ? 2 : 0;
}

}  // namespace

void add_detect_command(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand("detect", "Find the landmarks of image files and measure the effector (JSON Lines)");
  cmd->add_option("--config", args->config, "config file (default: built-in defaults = config/default.yaml)");
  cmd->add_option("--overlay", args->overlay,
                  "write an overlay image (squares, corners, sizes, effector); with several images OUT_<i>.ext");
  cmd->add_option("--truth", args->truth, "evaluate a recorded frame set (truth.jsonl) and print the accuracy table");
  cmd->add_option("images", args->images, "image files (JPEG, PNG, ...)");
  cmd->callback([args, &ctx] { run_detect(*args, ctx); });
}

}  // namespace cdpr::cli
