// The simulated camera in the loop: the vision detector measures the effector on SimCamera
// frames (JPEG -> io::MjpegDecoder -> YCbCr planes, as the daemon does) within 0.1 mm of the
// true pose, and SimCameraSource paces, stamps, samples the pose once per frame and delivers
// frames that decode to 1080p and detect. No timing assertions beyond what sleeping guarantees.
#include "cdpr/runtime/sim_camera_source.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "cdpr/config/config.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/vision/detector.hpp"
#include "run_program.hpp"

namespace cdpr::runtime {
namespace {

Config sim_config() { return load_config(CDPR_SOURCE_DIR "/config/sim.yaml"); }

vision::LandmarkDetector detector_for(const Config& cfg) {
  auto d = vision::LandmarkDetector::create(cfg.vision);
  EXPECT_TRUE(d) << d.error().message;
  return std::move(*d);
}

double effector_error_mm(const vision::DetectionResult& r, const Eigen::Vector2d& truth) {
  if (!r.ok || !r.has_effector) return 1e9;
  return std::hypot(r.effector.position_mm.x - truth.x(), r.effector.position_mm.y - truth.y());
}

TEST(SimCameraVision, DetectorMeasuresTheTruePoseWithinATenthOfAMillimetre) {
  const Config cfg = sim_config();
  auto cam = sim::SimCamera::create(cfg.robot, cfg.drives, cfg.vision, cfg.sim);
  ASSERT_TRUE(cam) << cam.error().message;
  auto det = detector_for(cfg);
  io::MjpegDecoder decoder;
  io::FrameBuffer frame(1920, 1080);
  std::vector<std::uint8_t> jpeg;
  const std::vector<Eigen::Vector2d> poses{{470, 450}, {250.3, 230.8}, {690.6, 240.1},
                                           {701.9, 680.4}, {240.7, 690.2}, {512.3, 333.3}};
  double worst = 0;
  for (const auto& pose : poses) {
    det.reset_tracking();
    ASSERT_TRUE((*cam)->render_jpeg(pose, jpeg));
    ASSERT_TRUE(decoder.decode(jpeg, frame));
    const auto& r = det.detect(frame.view());
    ASSERT_TRUE(r.ok) << r.error;
    ASSERT_TRUE(r.has_effector);
    EXPECT_EQ(r.mode, "similarity");
    ASSERT_EQ(r.landmarks.size(), cfg.vision.fixed_landmarks.size() + 1);
    const double e = effector_error_mm(r, pose);
    EXPECT_LT(e, 0.1) << "at " << pose.transpose() << " measured " << r.effector.position_mm.x << ", "
                      << r.effector.position_mm.y;
    worst = std::max(worst, e);
    // Tracking mode on the next frame of a moving robot measures it as well.
    const Eigen::Vector2d next = pose + Eigen::Vector2d(1.7, -0.9);
    ASSERT_TRUE((*cam)->render_jpeg(next, jpeg));
    ASSERT_TRUE(decoder.decode(jpeg, frame));
    const auto& t = det.detect(frame.view());
    EXPECT_LT(effector_error_mm(t, next), 0.1) << "tracked at " << next.transpose();
  }
  std::printf("SimCamera clean q85: worst effector error %.4f mm over %zu poses\n", worst, poses.size());
}

TEST(SimCameraSource, PacesStampsSamplesThePoseOncePerFrameAndDetects) {
  Config cfg = sim_config();
  cfg.sim.camera.rate_hz = 100;  // short test; the pacing is the same at 15 Hz
  int calls = 0;
  Eigen::Vector2d pose(400, 420);
  auto src = SimCameraSource::create(cfg, [&] {
    ++calls;
    pose += Eigen::Vector2d(2.0, 1.0);  // the robot moves between frames
    return pose;
  });
  ASSERT_TRUE(src) << src.error().message;
  EXPECT_EQ((*src)->describe(), "sim camera 1920x1080 @ 100 Hz (clean)");
  auto det = detector_for(cfg);
  io::FrameBuffer frame(1920, 1080);
  const std::int64_t period_ns = 10'000'000;
  std::int64_t last_ns = 0;
  for (int i = 0; i < 5; ++i) {
    const std::int64_t before = io::monotonic_now_ns();
    auto st = (*src)->grab(frame, 1.0);
    ASSERT_TRUE(st) << st.error().message;
    ASSERT_EQ(*st, io::GrabStatus::frame);
    EXPECT_EQ(calls, i + 1);
    EXPECT_EQ(frame.sequence, static_cast<std::uint64_t>(i));
    EXPECT_GE(frame.capture_ns, before - 1);
    if (i > 0) {
      EXPECT_GE(frame.capture_ns - last_ns, period_ns);
    }
    last_ns = frame.capture_ns;
    ASSERT_EQ(frame.width_px(), 1920);
    ASSERT_EQ(frame.height_px(), 1080);
    EXPECT_EQ(frame.view().cb.width, 960);
    EXPECT_EQ(frame.view().cb.height, 540);
    EXPECT_EQ((*src)->last_pose_mm(), pose);
    EXPECT_LT(effector_error_mm(det.detect(frame.view()), pose), 0.1) << "frame " << i;
  }
}

// A camera fault (sim.faults kind camera): from its time on, the frames show the camera turned
// about its centre by the given image shift. The detector notices the fixed landmarks moved and
// refits them on the first such frame; the effector measured against them then moves by what
// the turn's perspective does to the two-landmark measurement (printed: that is the effect the
// drift monitor has to notice), while it stays found.
TEST(SimCameraSource, ACameraBumpTurnsTheCameraAndTheLandmarksAreRefitted) {
  Config cfg = sim_config();
  cfg.sim.camera.rate_hz = 100;
  SimFault bump;
  bump.kind = SimFault::Kind::camera;
  // After the source is made (the times count from then), with room for slow runs (sanitizers).
  bump.at_s = 0.5 * test::test_time_scale();
  bump.amount = Eigen::Vector2d(3.0, -2.0);
  cfg.sim.faults = {bump};
  const Eigen::Vector2d pose(512.3, 333.3);
  auto det = detector_for(cfg);
  auto src = SimCameraSource::create(cfg, [&] { return pose; });
  ASSERT_TRUE(src) << src.error().message;
  const auto before = (*src)->camera().truth(pose);
  ASSERT_TRUE(before);
  io::FrameBuffer frame(1920, 1080);
  const double tilt_before_deg = (*src)->camera().spec().placement.tilt_x_deg;
  long refits_at_bump = -1;
  double worst_before_mm = 0, worst_after_mm = 0;
  int frames_before = 0, frames_after = 0;
  const int max_frames = static_cast<int>(400 * test::test_time_scale());
  for (int i = 0; i < max_frames && frames_after < 5; ++i) {
    auto st = (*src)->grab(frame, 1.0);
    ASSERT_TRUE(st) << st.error().message;
    ASSERT_EQ(*st, io::GrabStatus::frame);
    const long refits_before = det.fixed_refits();
    const double e = effector_error_mm(det.detect(frame.view()), pose);
    const bool turned = (*src)->camera().spec().placement.tilt_x_deg != tilt_before_deg;
    if (turned && refits_at_bump < 0) refits_at_bump = det.fixed_refits() - refits_before;
    (turned ? worst_after_mm : worst_before_mm) = std::max(turned ? worst_after_mm : worst_before_mm, e);
    ++(turned ? frames_after : frames_before);
  }
  ASSERT_GT(frames_before, 0);
  ASSERT_GT(frames_after, 0);
  EXPECT_LT(worst_before_mm, 0.1);
  EXPECT_LT(worst_after_mm, 2.0);  // found, and near: a bump is not a lost landmark
  // Every fixed landmark refitted on the first frame of the turned camera (not at its periodic age).
  EXPECT_EQ(refits_at_bump, static_cast<long>(cfg.vision.fixed_landmarks.size()));
  const auto after = (*src)->camera().truth(pose);
  ASSERT_TRUE(after);
  // The image moved by the bump (the landmarks away from the image centre a little differently:
  // the camera turned, it did not slide).
  for (std::size_t k = 0; k < before->landmarks.size(); ++k) {
    const Eigen::Vector2d moved = after->landmarks[k].center_px - before->landmarks[k].center_px;
    EXPECT_NEAR(moved.x(), 3.0, 0.75) << before->landmarks[k].name;
    EXPECT_NEAR(moved.y(), -2.0, 0.75) << before->landmarks[k].name;
  }
  std::printf("[ measured ] camera bumped by (3, -2) px at (%.1f, %.1f) mm: effector error %.3f mm before (%d frames), "
              "%.3f mm after (%d frames)\n",
              pose.x(), pose.y(), worst_before_mm, frames_before, worst_after_mm, frames_after);
}

TEST(SimCameraSource, TimesOutBeforeTheNextFrameAndHoldsFramesBackByTheLatency) {
  Config cfg = sim_config();
  cfg.sim.camera.rate_hz = 2;
  cfg.sim.camera.latency_s = 0.03;
  cfg.sim.camera.scene = "dim";
  int calls = 0;
  auto src = SimCameraSource::create(cfg, [&] {
    ++calls;
    return Eigen::Vector2d(470, 450);
  });
  ASSERT_TRUE(src) << src.error().message;
  EXPECT_EQ((*src)->describe(), "sim camera 1920x1080 @ 2 Hz (dim)");
  io::FrameBuffer frame(1920, 1080);
  auto first = (*src)->grab(frame, 1.0);
  ASSERT_TRUE(first);
  ASSERT_EQ(*first, io::GrabStatus::frame);
  EXPECT_GE(io::monotonic_now_ns(), frame.capture_ns + 30'000'000);  // delivered after the latency
  // The next exposure is 0.5 s after the first: a 10 ms wait times out without sampling the pose.
  auto second = (*src)->grab(frame, 0.01);
  ASSERT_TRUE(second);
  EXPECT_EQ(*second, io::GrabStatus::timeout);
  EXPECT_EQ(calls, 1);
}

TEST(SimCameraSource, PoseOutsideTheImageIsAnErrorForThatFrame) {
  Config cfg = sim_config();
  cfg.sim.camera.rate_hz = 1000;
  Eigen::Vector2d pose(5000, 450);
  auto src = SimCameraSource::create(cfg, [&] { return pose; });
  ASSERT_TRUE(src);
  io::FrameBuffer frame(1920, 1080);
  auto bad = (*src)->grab(frame, 1.0);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "landmark effector is outside the image");
  pose = Eigen::Vector2d(470, 450);
  auto good = (*src)->grab(frame, 1.0);
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ(frame.sequence, 1u);  // the failed frame still counted
  EXPECT_FALSE(SimCameraSource::create(cfg, {}));
}

// The daemon's way: rendered on the source's own thread, handed over as JPEG bytes (the vision
// stage decodes them). Frames keep their order and stamps; a consumer that stops taking them
// makes the camera lose frames, counted, not queue them up.
TEST(SimCameraSource, RenderThreadHandsOverJpegInOrderAndCountsLostFrames) {
  Config cfg = sim_config();
  cfg.sim.camera.rate_hz = 50;
  std::atomic<int> calls{0};
  auto src = SimCameraSource::create(cfg, [&] {
    ++calls;
    return Eigen::Vector2d(470, 450);
  }, true, true);
  ASSERT_TRUE(src) << src.error().message;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(calls.load(), 0);  // nothing rendered before the first grab
  io::FrameBuffer frame(1920, 1080);
  io::MjpegDecoder decoder;
  auto det = detector_for(cfg);
  std::int64_t last_capture = 0;
  std::uint64_t last_sequence = 0;
  for (int i = 0; i < 4; ++i) {
    auto st = (*src)->grab(frame, 2.0);
    ASSERT_TRUE(st) << st.error().message;
    ASSERT_EQ(*st, io::GrabStatus::frame);
    ASSERT_FALSE(frame.jpeg.empty());
    EXPECT_GE(frame.ready_ns, frame.capture_ns);
    if (i > 0) {
      EXPECT_GT(frame.sequence, last_sequence);
      EXPECT_GE(frame.capture_ns - last_capture, 20'000'000);
    }
    last_capture = frame.capture_ns;
    last_sequence = frame.sequence;
    ASSERT_TRUE(decoder.decode(frame.jpeg, frame));
    EXPECT_LT(effector_error_mm(det.detect(frame.view()), Eigen::Vector2d(470, 450)), 0.1) << "frame " << i;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // 20 deadlines, 4 slots
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*src)->grab(frame, 2.0));
  EXPECT_GT((*src)->frames_lost(), 0u);
}

}  // namespace
}  // namespace cdpr::runtime
