// Fuzz target: any bytes as an image file, through every way the project reads one, with
// detectors that live across inputs (tracking on), so a frame size that changes between frames
// (a camera reopened at another size, a batch of mixed files) is covered:
//   1. `cdpr detect`'s reader (io::ImageFile): a JPEG through the daemon's decoder to YCbCr
//      planes, anything else through OpenCV to BGR; then the detector on what it gave;
//   2. the daemon's frame path (io::decode_frame_file into a pooled 1920x1080 buffer, as frame
//      files and camera MJPEG are decoded) and the daemon's detector;
//   3. the file decoder (io::decode_jpeg_planes: frame evaluation, bench) and a detector.
// Each step gives a result or a one-line error: never a crash, UB, a leak or an exception.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "cdpr/io/frame_files.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/image_file.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/vision/detector.hpp"
#include "cdpr/io/jpeg_planes.hpp"

namespace {

using namespace cdpr;

void check_message(const std::string& m) {
  if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();  // one line, never empty
}

void check(const vision::DetectionResult& r) {
  if (!r.ok) check_message(r.error);
  for (const auto& l : r.landmarks) {
    for (const auto& c : l.corners_px) {
      if (!(c.x == c.x) || !(c.y == c.y)) __builtin_trap();  // a reported corner is a number
    }
  }
}

vision::LandmarkDetector make_detector() {
  VisionConfig cfg;
  cfg.tracking = true;
  auto d = vision::LandmarkDetector::create(cfg);
  if (!d) __builtin_trap();
  return std::move(*d);
}

struct State {
  State() {
    cv::setNumThreads(1);
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  }
  io::ImageFile cli_reader;
  vision::LandmarkDetector cli_detector = make_detector();
  io::MjpegDecoder daemon_decoder;
  io::FrameBuffer daemon_frame{1920, 1080};
  vision::LandmarkDetector daemon_detector = make_detector();
  vision::LandmarkDetector vision_detector = make_detector();
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static State s;
  const std::span<const std::uint8_t> bytes(data, size);

  if (auto r = s.cli_reader.decode(bytes, false); !r) {
    check_message(r.error().message);
  } else {
    check(s.cli_reader.has_planes() ? s.cli_detector.detect(s.cli_reader.planes())
                                    : s.cli_detector.detect_bgr(s.cli_reader.bgr_view()));
  }

  if (auto r = io::decode_frame_file(bytes, s.daemon_decoder, s.daemon_frame); !r) {
    check_message(r.error().message);
  } else {
    check(s.daemon_detector.detect(s.daemon_frame.view()));
  }

  if (auto p = io::decode_jpeg_planes(bytes); !p) {
    check_message(p.error().message);
  } else {
    check(s.vision_detector.detect(p->view()));
  }
  return 0;
}
