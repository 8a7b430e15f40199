// sim: config section, sim.camera: defaults match the documented files, every key is read, and
// every error class names the file, the line and the key path.
#include <gtest/gtest.h>

#include <string>

#include "cdpr/config/config.hpp"
#include "config_errors.hpp"

namespace cdpr {
namespace {

const std::string kMinimal = test::kMinimalConfig;
std::string error_of(const std::string& extra) { return test::config_error(kMinimal + extra, "t.yaml"); }

TEST(ConfigSimCamera, DefaultsAndDocumentedFiles) {
  const Config m = parse_config(kMinimal, "m.yaml");
  EXPECT_EQ(m.sim.camera.scene, "clean");
  EXPECT_EQ(m.sim.camera.jpeg_quality, 85);
  EXPECT_DOUBLE_EQ(m.sim.camera.rate_hz, 15.0);
  EXPECT_DOUBLE_EQ(m.sim.camera.latency_s, 0.0);
  for (const char* file : {CDPR_SOURCE_DIR "/config/default.yaml", CDPR_SOURCE_DIR "/config/sim.yaml"}) {
    const Config d = load_config(file);
    EXPECT_EQ(d.sim.camera.scene, m.sim.camera.scene) << file;
    EXPECT_EQ(d.sim.camera.jpeg_quality, m.sim.camera.jpeg_quality) << file;
    EXPECT_DOUBLE_EQ(d.sim.camera.rate_hz, m.sim.camera.rate_hz) << file;
    EXPECT_DOUBLE_EQ(d.sim.camera.latency_s, m.sim.camera.latency_s) << file;
  }
}

TEST(ConfigSimCamera, ReadsEveryKey) {
  const Config c = parse_config(kMinimal + "sim:\n  camera: {scene: dim, jpeg_quality: 70, rate_hz: 30, latency_s: 0.05}\n",
                                "t.yaml");
  EXPECT_EQ(c.sim.camera.scene, "dim");
  EXPECT_EQ(c.sim.camera.jpeg_quality, 70);
  EXPECT_DOUBLE_EQ(c.sim.camera.rate_hz, 30);
  EXPECT_DOUBLE_EQ(c.sim.camera.latency_s, 0.05);
  for (const char* s : sim_camera_scenes()) {
    EXPECT_EQ(parse_config(kMinimal + "sim:\n  camera: {scene: " + s + "}\n", "t.yaml").sim.camera.scene, s);
  }
}

TEST(ConfigSimCamera, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(error_of("sim:\n  camera:\n    scene: foggy\n"),
            "t.yaml:5: sim.camera.scene: expected one of clean, noisy, distortion, tilt, distractors, dim, parallax; "
            "got 'foggy'");
  EXPECT_EQ(error_of("sim:\n  camera:\n    jpeg_quality: 0\n"),
            "t.yaml:5: sim.camera.jpeg_quality: value 0 is out of range [1, 100]");
  EXPECT_NE(error_of("sim:\n  camera:\n    jpeg_quality: 85.5\n").find("t.yaml:5: sim.camera.jpeg_quality:"),
            std::string::npos);
  EXPECT_EQ(error_of("sim:\n  camera:\n    rate_hz: 0\n"), "t.yaml:5: sim.camera.rate_hz: must be positive");
  EXPECT_NE(error_of("sim:\n  camera:\n    rate_hz: fast\n").find("t.yaml:5: sim.camera.rate_hz:"), std::string::npos);
  EXPECT_EQ(error_of("sim:\n  camera:\n    latency_s: -0.1\n"),
            "t.yaml:5: sim.camera.latency_s: value -0.1 is out of range [0, 10]");
  EXPECT_NE(error_of("sim:\n  camera:\n    fps: 15\n").find("sim.camera.fps"), std::string::npos);
  EXPECT_NE(error_of("sim:\n  camera: 3\n").find("sim.camera"), std::string::npos);
}

}  // namespace
}  // namespace cdpr
