// lcm: and capture: config sections: defaults match the documented files, and every error
// class names the file, the line and the key path.
#include <gtest/gtest.h>

#include <string>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kMinimal = test::kMinimalConfig;
std::string error_of(const std::string& extra) { return test::config_error(kMinimal + extra, "t.yaml"); }

TEST(ConfigDaemon, DefaultsAndDocumentedFiles) {
  const Config m = parse_config(kMinimal, "m.yaml");
  EXPECT_EQ(m.lcm.url, "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(m.capture.source, "sim");
  EXPECT_EQ(m.capture.width_px, 1920);
  EXPECT_EQ(m.capture.height_px, 1080);
  EXPECT_DOUBLE_EQ(m.capture.fps, 30.0);
  ASSERT_EQ(m.capture.pixel_formats.size(), 2u);
  EXPECT_EQ(m.capture.pixel_formats[0], "mjpeg");
  const Config d = load_config(CDPR_SOURCE_DIR "/config/default.yaml");
  EXPECT_EQ(d.lcm.url, m.lcm.url);
  EXPECT_EQ(d.capture.source, m.capture.source);
  EXPECT_EQ(d.capture.device, m.capture.device);
  EXPECT_EQ(d.capture.pixel_formats, m.capture.pixel_formats);
  EXPECT_EQ(d.capture.buffers, m.capture.buffers);
  EXPECT_DOUBLE_EQ(d.capture.files_rate_hz, m.capture.files_rate_hz);
  EXPECT_EQ(d.capture.files_loop, m.capture.files_loop);
  EXPECT_DOUBLE_EQ(d.capture.reopen_initial_s, m.capture.reopen_initial_s);
  EXPECT_DOUBLE_EQ(d.capture.reopen_factor, m.capture.reopen_factor);
  EXPECT_DOUBLE_EQ(d.capture.reopen_max_s, m.capture.reopen_max_s);
  EXPECT_DOUBLE_EQ(d.capture.frame_timeout_s, m.capture.frame_timeout_s);
  const Config s = load_config(CDPR_SOURCE_DIR "/config/sim.yaml");
  EXPECT_EQ(s.capture.source, "sim");
  EXPECT_NE(s.lcm.url.find("ttl=0"), std::string::npos);
}

TEST(ConfigDaemon, ReadsEveryKeyAndResolvesFilesPath) {
  const Config c = parse_config(std::string(kMinimal) + R"(lcm: {url: "memq://"}
capture:
  source: files
  device: /dev/video2
  width_px: 1280
  height_px: 720
  fps: 60
  pixel_formats: [yuyv]
  buffers: 8
  files: {path: frames, rate_hz: 0, loop: false}
  reopen: {initial_s: 0.1, factor: 3, max_s: 5}
  frame_timeout_s: 1.5
)",
                                "t.yaml", "/etc/cdpr");
  EXPECT_EQ(c.lcm.url, "memq://");
  EXPECT_EQ(c.capture.source, "files");
  EXPECT_EQ(c.capture.device, "/dev/video2");
  EXPECT_EQ(c.capture.width_px, 1280);
  EXPECT_EQ(c.capture.height_px, 720);
  EXPECT_DOUBLE_EQ(c.capture.fps, 60);
  EXPECT_EQ(c.capture.pixel_formats, std::vector<std::string>{"yuyv"});
  EXPECT_EQ(c.capture.buffers, 8);
  EXPECT_EQ(c.capture.files_path, "/etc/cdpr/frames");
  EXPECT_DOUBLE_EQ(c.capture.files_rate_hz, 0);
  EXPECT_FALSE(c.capture.files_loop);
  EXPECT_DOUBLE_EQ(c.capture.reopen_initial_s, 0.1);
  EXPECT_DOUBLE_EQ(c.capture.reopen_factor, 3);
  EXPECT_DOUBLE_EQ(c.capture.reopen_max_s, 5);
  EXPECT_DOUBLE_EQ(c.capture.frame_timeout_s, 1.5);
}

TEST(ConfigDaemon, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of("lcm: {url: nonsense}\n"),
            "t.yaml:3: lcm.url: expected an LCM URL such as udpm://239.255.76.67:7667?ttl=0, got 'nonsense'");
  EXPECT_EQ(error_of("lcm: {url: 'udp://1.2.3.4:5'}\n"),
            "t.yaml:3: lcm.url: unknown LCM provider 'udp' (expected udpm, memq, file or tcpq)");
  EXPECT_EQ(error_of("lcm: {uri: x}\n").substr(0, 12), "t.yaml:3: lc");
  EXPECT_NE(error_of("lcm: {uri: x}\n").find("lcm.uri"), std::string::npos);
  EXPECT_EQ(error_of("capture: {source: usb}\n"),
            "t.yaml:3: capture.source: expected one of sim, v4l2, files; got 'usb'");
  EXPECT_EQ(error_of("capture:\n  device: ''\n"), "t.yaml:4: capture.device: must not be empty");
  EXPECT_NE(error_of("capture:\n  width_px: 8\n").find("t.yaml:4: capture.width_px:"), std::string::npos);
  EXPECT_NE(error_of("capture:\n  fps: fast\n").find("t.yaml:4: capture.fps:"), std::string::npos);
  EXPECT_EQ(error_of("capture:\n  pixel_formats: [h264]\n"),
            "t.yaml:4: capture.pixel_formats: expected mjpeg or yuyv, got 'h264'");
  EXPECT_EQ(error_of("capture:\n  pixel_formats: []\n"),
            "t.yaml:4: capture.pixel_formats: at least one pixel format is needed");
  EXPECT_NE(error_of("capture:\n  buffers: 2\n").find("t.yaml:4: capture.buffers:"), std::string::npos);
  EXPECT_NE(error_of("capture:\n  files: {rate_hz: -1}\n").find("capture.files.rate_hz:"), std::string::npos);
  EXPECT_NE(error_of("capture:\n  files: {loop: maybe}\n").find("capture.files.loop:"), std::string::npos);
  EXPECT_NE(error_of("capture:\n  files: {pth: x}\n").find("capture.files.pth"), std::string::npos);
  EXPECT_NE(error_of("capture:\n  reopen: {factor: 0.5}\n").find("capture.reopen.factor:"), std::string::npos);
  EXPECT_EQ(error_of("capture:\n  reopen: {initial_s: 5, max_s: 1}\n"),
            "t.yaml:4: capture.reopen: max_s must be at least initial_s");
  EXPECT_NE(error_of("capture:\n  frame_timeout_s: 0\n").find("capture.frame_timeout_s:"), std::string::npos);
  EXPECT_EQ(error_of("capture:\n  source: files\n"),
            "t.yaml:4: capture.files: source is 'files' but files.path is not set");
  EXPECT_NE(error_of("capture:\n  colour: red\n").find("capture.colour"), std::string::npos);
}

}  // namespace
}  // namespace cdpr
