// `cdpr camera list` and `cdpr camera grab` run in-process (the command's own code, through the
// same run_app as the cdpr program) against the emulated C920: what list reports is what the
// camera offers, grab writes the camera's own JPEG bytes (lossless, standard Huffman tables
// added), keeps a YUYV frame's planes, sets and reads back controls, and fails with one line.
#include <linux/videodev2.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/io/jpeg_write.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/io/v4l2_inventory.hpp"
#include "command.hpp"
#include "config/config_errors.hpp"
#include "support/temp_dir.hpp"
#include "uvc_test_support.hpp"

namespace cdpr::test {
namespace {

using fake_uvc::FakeUvc;
using ::testing::HasSubstr;

struct CliRun {
  int code;
  std::string out, err;
};

CliRun cdpr_camera(std::vector<std::string> args) {
  CLI::App app{"cdpr", "cdpr"};
  cli::Context ctx;
  cli::add_camera_command(app, ctx);
  args.insert(args.begin(), "camera");
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const int code = cli::run_app(app, ctx, std::move(args));
  CliRun r{code, testing::internal::GetCapturedStdout(), testing::internal::GetCapturedStderr()};
  return r;
}


std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

const std::string kDevice = fake_uvc::Config{}.path;

TEST(CameraList, DescribesWhatTheCameraOffers) {
  FakeUvc cam(camera_serving(320, 240));
  const auto info = io::describe_v4l2_device(kDevice);
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->driver, "uvcvideo");
  EXPECT_EQ(info->card, "HD Pro Webcam C920");
  EXPECT_TRUE(info->capture);
  ASSERT_EQ(info->formats.size(), 2u);
  auto size = [&](const std::string& fourcc, int w, int h) -> const io::V4l2FrameSize* {
    for (const auto& f : info->formats) {
      for (const auto& s : f.sizes) {
        if (f.fourcc == fourcc && s.width_px == w && s.height_px == h) return &s;
      }
    }
    return nullptr;
  };
  // Every mode of the camera, with its rates, fastest first.
  for (const fake_uvc::Mode& m : fake_uvc::c920_modes()) {
    const auto* s = size(m.fourcc == V4L2_PIX_FMT_MJPEG ? "MJPG" : "YUYV", m.width_px, m.height_px);
    ASSERT_NE(s, nullptr) << m.width_px << "x" << m.height_px;
    ASSERT_EQ(s->fps.size(), m.intervals.size());
    EXPECT_DOUBLE_EQ(s->fps[0], static_cast<double>(m.intervals[0].denominator) / m.intervals[0].numerator);
  }
  EXPECT_DOUBLE_EQ(size("MJPG", 1920, 1080)->fps[0], 30.0);
  EXPECT_EQ(size("YUYV", 1920, 1080)->fps, std::vector<double>{5.0});
  // Controls by the names capture.controls takes; a manual one inactive while auto is on.
  const io::V4l2ControlInfo* focus = nullptr;
  const io::V4l2ControlInfo* exposure = nullptr;
  for (const auto& c : info->controls) {
    if (c.name == "focus_absolute") focus = &c;
    if (c.name == "auto_exposure") exposure = &c;
  }
  ASSERT_NE(focus, nullptr);
  EXPECT_EQ(focus->id, static_cast<std::uint32_t>(V4L2_CID_FOCUS_ABSOLUTE));
  EXPECT_TRUE(focus->inactive);
  EXPECT_EQ(focus->value, cam.control(V4L2_CID_FOCUS_ABSOLUTE));
  ASSERT_NE(exposure, nullptr);
  ASSERT_EQ(exposure->menu.size(), 2u);  // a C920 offers manual and aperture priority only
  EXPECT_EQ(exposure->menu[0].first, V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(exposure->menu[1].first, V4L2_EXPOSURE_APERTURE_PRIORITY);
}

TEST(CameraList, CommandPrintsOneJsonLinePerDeviceOrATable) {
  FakeUvc cam(camera_serving(320, 240));
  const CliRun json = cdpr_camera({"list", "--device", kDevice});
  ASSERT_EQ(json.code, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  EXPECT_EQ(j["device"], kDevice);
  EXPECT_EQ(j["card"], "HD Pro Webcam C920");
  EXPECT_EQ(j["formats"][0]["fourcc"], "MJPG");
  bool has_focus = false;
  for (const auto& c : j["controls"]) has_focus |= c["name"] == "focus_automatic_continuous";
  EXPECT_TRUE(has_focus);

  const CliRun text = cdpr_camera({"list", "--device", kDevice, "--text"});
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("HD Pro Webcam C920 (uvcvideo"));
  EXPECT_THAT(text.out, HasSubstr("1920x1080: 30 24 20 15 10 7.5 5 fps"));
  EXPECT_THAT(text.out, HasSubstr("focus_absolute: integer"));
}

TEST(CameraList, AMissingDeviceOrAFileIsOneLineAndExitOne) {
  const TempDir tmp("cdpr-camera-");
  const std::string dir = tmp.path().string();
  const CliRun missing = cdpr_camera({"list", "--device", dir + "/video9"});
  EXPECT_EQ(missing.code, 1);
  EXPECT_EQ(missing.err, "cdpr camera list: " + dir + "/video9: No such file or directory\n");
  const CliRun file = cdpr_camera({"list", "--device", dir});
  EXPECT_EQ(file.code, 1);
  EXPECT_EQ(file.err, "cdpr camera list: " + dir + ": not a device\n");
  const CliRun none = cdpr_camera({"list", "--dir", dir});
  EXPECT_EQ(none.code, 1);
  EXPECT_THAT(none.err, HasSubstr("no video devices in " + dir));
}

TEST(CameraGrab, MjpegIsTheCamerasOwnFrameWithTheStandardTablesAdded) {
  const auto scene = scenes(640, 480, 1);  // one scene: every frame is this JPEG
  fake_uvc::Config cfg;
  cfg.frames = fake_uvc::jpeg_frames(scene);  // served without DHT, as a C920 sends
  FakeUvc cam(cfg);
  const TempDir tmp("cdpr-camera-");
  const std::string out = (tmp / "frame.jpg").string();
  const CliRun r = cdpr_camera({"grab", "--device", kDevice, "--width", "640", "--height", "480", "--out", out, "--skip", "3"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "MJPG");
  EXPECT_EQ(j["width_px"], 640);
  EXPECT_EQ(j["written"], "the camera's JPEG, standard Huffman tables added");
  const std::vector<std::uint8_t> written = read_bytes(out);
  EXPECT_EQ(j["bytes"], written.size());
  ASSERT_TRUE(io::jpeg_has_huffman_tables(written));
  // Lossless: without the tables it is byte for byte what the camera sent.
  EXPECT_EQ(fake_uvc::strip_dht(written), fake_uvc::strip_dht(scene[0]));
  // The added tables are the standard ones: a reader that takes them decodes the scene itself.
  const cv::Mat got = cv::imdecode(written, cv::IMREAD_COLOR), want = cv::imdecode(scene[0], cv::IMREAD_COLOR);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(cv::norm(got, want, cv::NORM_INF), 0.0);
  EXPECT_GE(cam.stats().frames_sent, 4u);  // three let pass first
  EXPECT_EQ(cam.stats().open_fds, 0);
  EXPECT_EQ(cam.stats().live_mappings, 0);
}

TEST(CameraGrab, YuyvKeepsThePlanesTheDaemonWouldSee) {
  FakeUvc cam(camera_serving(640, 480, 1));
  const TempDir tmp("cdpr-camera-");
  const std::string out = (tmp / "frame.jpeg").string();
  const CliRun r = cdpr_camera({"grab", "--device", kDevice, "--format", "yuyv", "--width", "640", "--height", "480",
                             "--out", out, "--skip", "0"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["format"], "YUYV");
  auto camera = open_camera(options(640, 480, 30, {"yuyv"}));
  ASSERT_TRUE(camera);
  io::FrameBuffer direct(640, 480), from_file(640, 480);
  ASSERT_EQ(camera->grab(direct, 1.0).value(), io::GrabStatus::frame);
  io::MjpegDecoder decoder;
  const auto bytes = read_bytes(out);
  ASSERT_TRUE(decoder.decode(bytes, from_file));
  const std::vector<std::uint8_t> a = planes(direct), b = planes(from_file);
  ASSERT_EQ(a.size(), b.size());
  int worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(int(a[i]) - int(b[i])));
  EXPECT_LE(worst, 2);  // JPEG quality 100 of the same planes
}

TEST(CameraGrab, ControlsFromTheConfigAndTheFlagsAreSetAndReadBack) {
  FakeUvc cam(camera_serving(320, 240));
  const TempDir tmp("cdpr-camera-");
  const std::string dir = tmp.path().string();
  std::ofstream(dir + "/robot.yaml") << kMinimalConfig << "capture:\n  source: v4l2\n  device: " << kDevice
                                     << "\n  width_px: 320\n  height_px: 240\n"
                                        "  controls: {focus_automatic_continuous: 0, focus_absolute: 40}\n";
  const CliRun r = cdpr_camera({"grab", "--config", dir + "/robot.yaml", "--control", "white_balance_automatic=0",
                             "--out", dir + "/f.jpg", "--skip", "1"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_AUTO), 0);
  EXPECT_EQ(cam.control(V4L2_CID_FOCUS_ABSOLUTE), 40);
  EXPECT_EQ(cam.control(V4L2_CID_AUTO_WHITE_BALANCE), 0);
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["controls"].size(), 3u);
  for (const auto& c : j["controls"]) {
    EXPECT_EQ(c["held"], c["wanted"]) << c.dump();
    EXPECT_TRUE(c["note"].is_null()) << c.dump();
  }
}

TEST(CameraGrab, BadArgumentsAreExitTwo) {
  const TempDir tmp("cdpr-camera-");
  const std::string dir = tmp.path().string();
  const CliRun png = cdpr_camera({"grab", "--device", kDevice, "--out", dir + "/f.png"});
  EXPECT_EQ(png.code, 2);
  EXPECT_THAT(png.err, HasSubstr("name it .jpg or .jpeg"));
  const CliRun control = cdpr_camera({"grab", "--device", kDevice, "--out", dir + "/f.jpg", "--control", "zoom=3"});
  EXPECT_EQ(control.code, 2);
  EXPECT_EQ(control.err, "cdpr: --control zoom=3: unknown camera control 'zoom'\n");
  const CliRun value = cdpr_camera({"grab", "--out", dir + "/f.jpg", "--control", "focus_absolute=near"});
  EXPECT_EQ(value.code, 2);
  EXPECT_THAT(value.err, HasSubstr("the value must be an integer"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/f.jpg"));
}

TEST(CameraGrab, AnUnpluggedOrSilentCameraFailsWithOneLineAndWritesNothing) {
  const TempDir tmp("cdpr-camera-");
  const std::string dir = tmp.path().string();
  FakeUvc cam(camera_serving(320, 240));
  cam.cue({2, fake_uvc::Fault::stall, 60.0});  // virtual clock: the wait costs no real time
  const CliRun silent = cdpr_camera({"grab", "--device", kDevice, "--width", "320", "--height", "240", "--out",
                                  dir + "/f.jpg", "--timeout-s", "1"});
  EXPECT_EQ(silent.code, 1);
  EXPECT_THAT(silent.err, HasSubstr("no frame within 1"));
  EXPECT_EQ(std::count(silent.err.begin(), silent.err.end(), '\n'), 1);
  cam.unplug();
  const CliRun gone = cdpr_camera({"grab", "--device", kDevice, "--out", dir + "/f.jpg"});
  EXPECT_EQ(gone.code, 1);
  EXPECT_THAT(gone.err, HasSubstr(kDevice));
  EXPECT_FALSE(std::filesystem::exists(dir + "/f.jpg"));
  EXPECT_EQ(cam.stats().open_fds, 0);
}

TEST(JpegTables, AnythingButAJpegHeaderIsAnError) {
  const std::vector<std::uint8_t> junk{0x89, 'P', 'N', 'G', 0, 0, 0, 0};
  EXPECT_FALSE(io::with_huffman_tables(junk));
  auto jpeg = scenes(64, 48, 1)[0];
  EXPECT_TRUE(io::with_huffman_tables(jpeg));
  jpeg.resize(20);  // the header cut short
  EXPECT_FALSE(io::with_huffman_tables(jpeg));
}

}  // namespace
}  // namespace cdpr::test
