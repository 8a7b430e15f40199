// `cdpr view` in a real browser: the daemon on the simulator, `cdpr view --port 0` against it,
// the page loaded in headless Chromium (Debian's chromium, installed by scripts/setup-deps).
// Read from the page itself: the camera image is there and not blank (a screenshot, decoded),
// the numbers change between two reads of the DOM, and the overlay's landmark corners (SVG
// points in frame pixels) are those the detector published for the same frame on
// CDPR_LANDMARKS, within 2 px; in the screenshot the fixed landmark's red square is where the
// overlay puts it.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cdpr/landmarks_t.hpp>

#include "cdpr/io/lcm_bus.hpp"
#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"

namespace cdpr::test {
namespace {

constexpr const char* kWindow = "1500,1000";

// Every CDPR_LANDMARKS message heard, by frame sequence, received on a thread of its own.
class LandmarksListener {
 public:
  explicit LandmarksListener(const std::string& url) : bus_(std::move(*io::open_lcm_bus(url))) {
    (void)bus_->subscribe("CDPR_LANDMARKS", [this](std::string_view, std::span<const std::uint8_t> d) {
      if (auto m = io::decode_message<cdpr::landmarks_t>(d)) {
        const std::lock_guard<std::mutex> lock(m_);
        by_sequence_[m->frame_sequence] = *m;
      }
    });
    thread_ = std::thread([this] {
      while (!stop_) (void)bus_->handle(0.05);
    });
  }
  ~LandmarksListener() {
    stop_ = true;
    thread_.join();
  }
  std::optional<cdpr::landmarks_t> find(std::int64_t sequence) {
    const std::lock_guard<std::mutex> lock(m_);
    auto it = by_sequence_.find(sequence);
    if (it == by_sequence_.end()) return std::nullopt;
    return it->second;
  }

 private:
  std::unique_ptr<io::Bus> bus_;
  std::mutex m_;
  std::map<std::int64_t, cdpr::landmarks_t> by_sequence_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::string chromium(const std::string& what, const std::string& url) {
  return "timeout 120 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=" +
         std::string(kWindow) + " --virtual-time-budget=1500 " + what + " '" + url + "' 2>/dev/null";
}

std::string attribute(const std::string& dom, const std::string& element_regex, const std::string& name) {
  std::smatch m;
  const std::regex re(element_regex + "[^>]*\\b" + name + "=\"([^\"]*)\"");
  return std::regex_search(dom, m, re) ? m[1].str() : std::string();
}

std::string text_of(const std::string& dom, const std::string& id) {
  std::smatch m;
  const std::regex re("id=\"" + id + "\">([^<]*)<");
  return std::regex_search(dom, m, re) ? m[1].str() : std::string();
}

std::vector<double> numbers(const std::string& s) {
  std::vector<double> v;
  std::string t = s;
  for (char& c : t) {
    if (c == ',') c = ' ';
  }
  std::istringstream in(t);
  double x = 0;
  while (in >> x) v.push_back(x);
  return v;
}

// The overlay's landmark polygons: name -> the four corners' x y (frame px).
std::map<std::string, std::vector<double>> overlay_landmarks(const std::string& dom) {
  std::map<std::string, std::vector<double>> out;
  const std::regex re("<polygon class=\"landmark\" data-name=\"([^\"]*)\" points=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(dom.begin(), dom.end(), re); it != std::sregex_iterator(); ++it) {
    out[(*it)[1].str()] = numbers((*it)[2].str());
  }
  return out;
}

struct ViewInBrowser : ::testing::Test {
  void SetUp() override {
    ASSERT_EQ(run("command -v chromium").exit_code, 0)
        << "chromium is not installed: this test loads the page in headless Chromium; run scripts/setup-deps";
    dir = testing::TempDir() + "/view_browser";
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir + "/state");
    lcm_url = test_lcm_url();
    daemon = std::make_unique<ChildProcess>(
        std::vector<std::string>{servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", lcm_url,
                                 "--state-dir", dir + "/state"},
        std::vector<std::string>{}, dir + "/servod.log");
    ASSERT_TRUE(wait_for_daemon(lcm_url, 60)) << daemon->log();
    listener = std::make_unique<LandmarksListener>(lcm_url);
    view = std::make_unique<ChildProcess>(
        std::vector<std::string>{cdpr_exe(), "view", "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url",
                                 lcm_url, "--port", "0"},
        std::vector<std::string>{}, dir + "/view.log");
    for (int i = 0; i < 100 && page.empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      std::smatch m;
      const std::string log = view->log();
      if (std::regex_search(log, m, std::regex("http://127\\.0\\.0\\.1:[0-9]+/"))) page = m[0].str();
    }
    ASSERT_FALSE(page.empty()) << "cdpr view printed no URL: " << view->log();
  }
  void TearDown() override {
    if (view) view->signal(SIGTERM);
    if (daemon) daemon->signal(SIGTERM);
    if (view) {
      EXPECT_EQ(view->wait(10), 0) << view->log();
    }
    if (daemon) (void)daemon->wait(15);
  }
  std::string dir, lcm_url, page;
  std::unique_ptr<ChildProcess> daemon, view;
  std::unique_ptr<LandmarksListener> listener;
};

TEST_F(ViewInBrowser, ShowsTheImageLiveNumbersAndAnOverlayOnTheLandmarks) {
  const RunResult first = run(chromium("--dump-dom", page));
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::string shot = dir + "/view.png";
  ASSERT_EQ(run(chromium("--screenshot=" + shot, page)).exit_code, 0);
  const RunResult second = run(chromium("--dump-dom", page));
  ASSERT_EQ(second.exit_code, 0) << second.err;

  // Live numbers: the control step counter and the frames captured moved on between the reads.
  const std::string seq1 = text_of(first.out, "state-sequence"), seq2 = text_of(second.out, "state-sequence");
  ASSERT_FALSE(seq1.empty()) << first.out;
  EXPECT_NE(seq1, seq2);
  EXPECT_NE(text_of(first.out, "health-captured"), text_of(second.out, "health-captured"));

  // The overlay of the frame shown sits on the detector's corners of that same frame.
  const std::string dom = second.out;
  ASSERT_EQ(attribute(dom, "<svg id=\"view\"", "data-image-loaded"), "1") << dom;
  const std::int64_t frame = std::stoll(attribute(dom, "<svg id=\"view\"", "data-frame-sequence"));
  const std::optional<cdpr::landmarks_t> det = listener->find(frame);
  ASSERT_TRUE(det) << "no CDPR_LANDMARKS heard for frame " << frame;
  const auto marks = overlay_landmarks(dom);
  ASSERT_EQ(marks.size(), det->landmarks.size());
  for (const cdpr::landmark_t& l : det->landmarks) {
    ASSERT_TRUE(marks.count(l.name)) << l.name;
    const std::vector<double>& xy = marks.at(l.name);
    ASSERT_EQ(xy.size(), 8u) << l.name;
    for (std::size_t k = 0; k < 4; ++k) {
      EXPECT_NEAR(xy[2 * k], l.corners_px[k][0], 2.0) << l.name << " corner " << k;
      EXPECT_NEAR(xy[2 * k + 1], l.corners_px[k][1], 2.0) << l.name << " corner " << k;
    }
  }
  // The picture spans the frame's pixels: the JPEG's width times its step is the frame's width.
  const double frame_w = numbers(attribute(dom, "<svg id=\"view\"", "viewBox"))[2];
  const double image_w = std::stod(attribute(dom, "<image id=\"frame\"", "width"));
  EXPECT_NEAR(image_w, frame_w, 3.0);

  // The image is there and not blank, and the fixed landmark is red where the overlay has it.
  const cv::Mat png = cv::imread(shot, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty()) << shot;
  const std::vector<double> r = numbers(attribute(dom, "<svg id=\"view\"", "data-screen-rect"));
  ASSERT_EQ(r.size(), 4u);
  const cv::Rect area(static_cast<int>(r[0]) + 1, static_cast<int>(r[1]) + 1, static_cast<int>(r[2]) - 2, static_cast<int>(r[3]) - 2);
  ASSERT_TRUE((area & cv::Rect(0, 0, png.cols, png.rows)) == area) << "the frame is off the screenshot";
  cv::Mat gray;
  cv::cvtColor(png(area), gray, cv::COLOR_BGR2GRAY);
  cv::Scalar mean, sd;
  cv::meanStdDev(gray, mean, sd);
  EXPECT_GT(sd[0], 10.0) << "the camera image looks blank (grey level sd " << sd[0] << ")";
  const cdpr::landmark_t& ul = det->landmarks.front();
  const double sx = r[0] + (ul.center_px[0] + 0.5) / frame_w * r[2];
  const double sy = r[1] + (ul.center_px[1] + 0.5) / frame_w * r[2];
  const cv::Vec3b px = png.at<cv::Vec3b>(static_cast<int>(sy), static_cast<int>(sx));
  EXPECT_GT(static_cast<int>(px[2]), static_cast<int>(px[1]) + 60) << ul.name << " is not red on the screen at " << sx << "," << sy;
}

TEST(ViewCli, BadPortBindOrAPortInUseIsOneLineAndNonZero) {
  const RunResult bad_port = run(cdpr_exe() + " view --port 70000");
  EXPECT_EQ(bad_port.exit_code, 2);
  EXPECT_NE(bad_port.err.find("--port"), std::string::npos) << bad_port.err;
  const RunResult bad_bind = run(cdpr_exe() + " view --bind nowhere --port 0");
  EXPECT_EQ(bad_bind.exit_code, 2);
  EXPECT_NE(bad_bind.err.find("'nowhere' is not an IPv4 or IPv6 address"), std::string::npos) << bad_bind.err;
  const RunResult foreign = run(cdpr_exe() + " view --bind 192.0.2.1 --port 0");  // TEST-NET: not ours
  EXPECT_EQ(foreign.exit_code, 1);
  EXPECT_NE(foreign.err.find("cannot listen on 192.0.2.1"), std::string::npos) << foreign.err;
  for (const RunResult* r : {&bad_port, &bad_bind, &foreign}) {
    EXPECT_EQ(std::count(r->err.begin(), r->err.end(), '\n'), 1) << r->err;
  }
}

TEST(ViewCli, APortInUseIsOneLineAndNonZeroAndCommandsNeedTheFlag) {
  const std::string dir = testing::TempDir() + "/view_port";
  std::filesystem::create_directories(dir);
  ChildProcess first({cdpr_exe(), "view", "--lcm-url", test_lcm_url(), "--port", "0"}, {}, dir + "/first.log");
  std::string url;
  for (int i = 0; i < 100 && url.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::smatch m;
    const std::string log = first.log();
    if (std::regex_search(log, m, std::regex("http://127\\.0\\.0\\.1:([0-9]+)/"))) url = m[0].str();
  }
  ASSERT_FALSE(url.empty()) << first.log();
  const std::string port = url.substr(url.rfind(':') + 1, url.size() - url.rfind(':') - 2);
  const RunResult second = run("timeout 10 " + cdpr_exe() + " view --lcm-url '" + test_lcm_url() + "' --port " + port);
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_NE(second.err.find("Address already in use"), std::string::npos) << second.err;
  EXPECT_EQ(std::count(second.err.begin(), second.err.end(), '\n'), 1) << second.err;
  // Without --allow-commands the command endpoints refuse.
  const RunResult stop = run("curl -s -o /dev/null -w '%{http_code}' -d '' -H 'X-CDPR-Command: 1' " + url + "api/command/stop");
  EXPECT_EQ(stop.out, "403");
  first.signal(SIGTERM);
  EXPECT_EQ(first.wait(10), 0) << first.log();
}

}  // namespace
}  // namespace cdpr::test
