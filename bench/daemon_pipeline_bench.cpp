// The daemon's per-frame stages on one thread, and what a frame costs from its JPEG bytes to the
// state message that uses it (the compute floor of the frame-to-state latency; the running
// daemon adds the camera's exposure-to-delivery time and queueing, reported in CDPR_HEALTH):
//   decode (MJPEG -> pooled YCbCr planes), detect (tracking), control tick (Controller over the
//   link proxy), state message (LCM encode); and the vision thread's decode + detect of a tracked
//   frame with the whole frame decoded and with only the tracking windows decoded.
// Baseline in the same binary: the starting prototype's per-frame path, cv::imdecode to BGR
// and the starting method (vision/scale_method.hpp).
// Frames: the simulated camera (sim/sim_camera.hpp) on config/sim.yaml at several poses.
#include <benchmark/benchmark.h>

#include <array>
#include <span>
#include <vector>

#include <cdpr/state_t.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/config/config.hpp"
#include "cdpr/control/controller.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/jpeg_write.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/robot/robot_model.hpp"
#include "cdpr/runtime/image_tap.hpp"
#include "cdpr/runtime/link_proxy.hpp"
#include "cdpr/sim/sim_camera.hpp"
#include "cdpr/vision/detector.hpp"
#include "cdpr/vision/scale_method.hpp"

namespace {

using namespace cdpr;
using namespace cdpr::control;

struct Frames {
  Config cfg = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  std::vector<std::vector<std::uint8_t>> jpegs;
  Frames() {
    auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
    if (!cam) throw std::runtime_error(cam.error().message);
    for (int i = 0; i < 8; ++i) {
      std::vector<std::uint8_t> j;
      // Consecutive frames of a slow move: what tracking sees.
      if (!(*cam)->render_jpeg(Eigen::Vector2d(470 + 0.5 * i, 450 + 0.3 * i), j)) throw std::runtime_error("render");
      jpegs.push_back(std::move(j));
    }
  }
};

const Frames& frames() {
  static const Frames f;
  return f;
}

void BM_Stage_Decode_MJPEG(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  std::size_t i = 0;
  for (auto _ : state) {
    if (!dec.decode(f.jpegs[i++ % f.jpegs.size()], buf)) state.SkipWithError("decode");
    benchmark::DoNotOptimize(buf.y_data());
  }
}
BENCHMARK(BM_Stage_Decode_MJPEG)->Unit(benchmark::kMillisecond);

void BM_Stage_Detect_Tracking(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  std::vector<io::FrameBuffer> bufs;
  for (std::size_t k = 0; k < f.jpegs.size(); ++k) {
    bufs.emplace_back(1920, 1080);
    (void)dec.decode(f.jpegs[k], bufs.back());
  }
  auto det = vision::LandmarkDetector::create(f.cfg.vision);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& r = det->detect(bufs[i++ % bufs.size()].view());
    if (!r.ok) state.SkipWithError("detect");
  }
}
BENCHMARK(BM_Stage_Detect_Tracking)->Unit(benchmark::kMillisecond);

// What the vision thread does per tracked frame, decode + detect, two ways in the same run:
// the whole frame decoded (turbojpeg), and only the MCUs under the tracking windows
// (capture.decode_windows, the daemon's default). The windows come from the detector's state
// after the previous frame, as in the vision stage.
void BM_Vision_DecodeDetect_Tracking_WholeFrame(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  auto det = vision::LandmarkDetector::create(f.cfg.vision);
  std::size_t i = 0;
  for (auto _ : state) {
    if (!dec.decode(f.jpegs[i++ % f.jpegs.size()], buf)) state.SkipWithError("decode");
    if (!det->detect(buf.view()).ok) state.SkipWithError("detect");
  }
}
BENCHMARK(BM_Vision_DecodeDetect_Tracking_WholeFrame)->Unit(benchmark::kMillisecond);

void BM_Vision_DecodeDetect_Tracking_Windows(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  auto det = vision::LandmarkDetector::create(f.cfg.vision);
  std::array<PixelRect, 32> windows{};
  std::size_t i = 0;
  long partial = 0, frames_done = 0;
  for (auto _ : state) {
    const auto& jpeg = f.jpegs[i++ % f.jpegs.size()];
    const int n = det->tracking_windows(windows);
    const vision::DetectionResult* r = nullptr;
    if (n > 0 && dec.decode_windows(jpeg, std::span(windows.data(), static_cast<std::size_t>(n)), buf)) {
      r = &det->detect_windows(buf.view());
      if (!r->full_frame_needed) ++partial;
    }
    if (r == nullptr || r->full_frame_needed) {
      (void)dec.decode(jpeg, buf);
      r = &det->detect(buf.view());
    }
    if (!r->ok) state.SkipWithError("detect");
    ++frames_done;
  }
  state.counters["partial_share"] = frames_done > 0 ? static_cast<double>(partial) / static_cast<double>(frames_done) : 0;
}
BENCHMARK(BM_Vision_DecodeDetect_Tracking_Windows)->Unit(benchmark::kMillisecond);

// What the user's view adds to the vision thread: one decimated copy of a 1920x1080 frame into
// the image tap (runtime/image_tap.hpp), made at most lcm.image_rate_hz times a second, after
// the frame's measurement is published. Compare with BM_Stage_Detect_Tracking above.
void BM_Stage_ImageTap_Copy(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  (void)dec.decode(f.jpegs[0], buf);
  runtime::ImageTap tap(5.0, 1920, 1080);
  std::int64_t now_ns = 0;
  for (auto _ : state) {
    now_ns += 1'000'000'000;  // always due
    if (!tap.offer(buf, now_ns)) state.SkipWithError("offer");
  }
}
BENCHMARK(BM_Stage_ImageTap_Copy)->Unit(benchmark::kMicrosecond);

// The image thread's work per CDPR_IMAGE message (off the frame path, at nice +10): the copy
// encoded as a JPEG.
void BM_Image_Encode(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  (void)dec.decode(f.jpegs[0], buf);
  runtime::ImageTap tap(5.0, 1920, 1080);
  (void)tap.offer(buf, 1);
  const runtime::ImageCopy* copy = tap.take();
  for (auto _ : state) {
    auto jpeg = io::encode_jpeg_planes(copy->view(), 80);
    if (!jpeg) state.SkipWithError("encode");
    benchmark::DoNotOptimize(jpeg->data());
  }
}
BENCHMARK(BM_Image_Encode)->Unit(benchmark::kMillisecond);

// The controller at rest behind the link proxy (no link thread: its reports stay the initial
// ones), fed a new measurement every tick.
void BM_Stage_ControlTick(benchmark::State& state) {
  const Frames& f = frames();
  runtime::LinkChannel channel;
  runtime::LinkProxy proxy(channel, 0.1);
  Controller ctl(controller_options(f.cfg), *RobotModel::create(f.cfg.robot, f.cfg.drives), proxy);
  ControllerInput in;
  EffectorMeasurement& m = in.latest;
  m.found = true;
  m.pose_mm = Eigen::Vector2d(470, 450);
  double t = 1.0;
  for (auto _ : state) {
    ++m.generation;
    m.frame_time_s = t - 0.03;
    in.now_s = t;
    (void)ctl.tick(in);
    t += 0.002;
    benchmark::DoNotOptimize(ctl.status().measured_mm);
  }
}
BENCHMARK(BM_Stage_ControlTick)->Unit(benchmark::kMicrosecond);

void BM_Stage_StateMessage_Encode(benchmark::State& state) {
  cdpr::state_t s{};
  s.mode = "moving";
  s.cable_count = 4;
  s.cable_length_mm.assign(4, 650.0);
  s.target_steps.assign(4, 1000);
  s.reported_steps.assign(4, 1000);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(s.getEncodedSize()));
  for (auto _ : state) {
    s.utime += 2000;
    benchmark::DoNotOptimize(s.encode(buf.data(), 0, static_cast<int>(buf.size())));
  }
}
BENCHMARK(BM_Stage_StateMessage_Encode)->Unit(benchmark::kMicrosecond);

// Everything a frame goes through on its way to the state message, back to back.
void BM_Project_FrameToState(benchmark::State& state) {
  const Frames& f = frames();
  io::MjpegDecoder dec;
  io::FrameBuffer buf(1920, 1080);
  auto det = vision::LandmarkDetector::create(f.cfg.vision);
  runtime::LinkChannel channel;
  runtime::LinkProxy proxy(channel, 0.1);
  Controller ctl(controller_options(f.cfg), *RobotModel::create(f.cfg.robot, f.cfg.drives), proxy);
  cdpr::state_t s{};
  s.cable_count = 4;
  s.cable_length_mm.assign(4, 0.0);
  s.target_steps.assign(4, 0);
  s.reported_steps.assign(4, 0);
  std::vector<std::uint8_t> out(512);
  ControllerInput in;
  EffectorMeasurement& m = in.latest;
  double t = 1.0;
  std::size_t i = 0;
  for (auto _ : state) {
    (void)dec.decode(f.jpegs[i++ % f.jpegs.size()], buf);
    const auto& r = det->detect(buf.view());
    ++m.generation;
    m.found = r.ok && r.has_effector;
    m.pose_mm = Eigen::Vector2d(r.effector.position_mm.x, r.effector.position_mm.y);
    m.frame_time_s = t;
    in.now_s = t;
    (void)ctl.tick(in);
    t += 0.002;
    s.measured = {ctl.status().measured_mm.x(), ctl.status().measured_mm.y()};
    benchmark::DoNotOptimize(s.encode(out.data(), 0, static_cast<int>(out.size())));
  }
}
BENCHMARK(BM_Project_FrameToState)->Unit(benchmark::kMillisecond);

// The prototype's path for the same frames: decode to BGR with OpenCV, the starting method.
void BM_Baseline_FrameToPosition_imdecode_StartingMethod(benchmark::State& state) {
  const Frames& f = frames();
  vision::DetectionResult r;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& j = f.jpegs[i++ % f.jpegs.size()];
    const cv::Mat bgr = cv::imdecode(cv::Mat(1, static_cast<int>(j.size()), CV_8UC1, const_cast<std::uint8_t*>(j.data())),
                                     cv::IMREAD_COLOR);
    const vision::BgrView view{bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step), 3};
    vision::detect_scale(view, f.cfg.vision, r);
    benchmark::DoNotOptimize(r.effector.position_mm);
  }
}
BENCHMARK(BM_Baseline_FrameToPosition_imdecode_StartingMethod)->Unit(benchmark::kMillisecond);

}  // namespace
