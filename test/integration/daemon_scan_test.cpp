// The profile scan on the robot, in sim mode end to end: cdpr-servod on config/sim.yaml (the
// simulated board with its rotary axis, the simulated effector camera, the head camera rendered
// at the simulator's true effector pose and rotary angle), `cdpr ctl scan` of 3 sections x 8
// views of the connector, then the folder reconstructed (in-process and with `cdpr scan
// reconstruct`) against the renderer's truth with the bounds of docs/scanning.md. The plane and
// the axis are calibrated from rendered frames of the same head (`cdpr sim render-scan`). Also:
// a scan stopped halfway leaves no folder, and bad plans, arguments and configs are refused
// with one line and exit 2.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "cdpr/scan/axis_calibration.hpp"
#include "cdpr/scan/plan.hpp"
#include "cdpr/scan/plane_calibration.hpp"
#include "cdpr/scan/reconstruct.hpp"
#include "cdpr/scan/segment.hpp"
#include "cdpr/sim/scan_render.hpp"
#include "support/closed_loop_turn.hpp"
#include "daemon_client_support.hpp"
#include "daemon_process_support.hpp"
#include "run_program.hpp"
#include <opencv2/imgcodecs.hpp>

namespace cdpr::test {
namespace {

namespace fs = std::filesystem;
using V2 = Eigen::Vector2d;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// The plane and the axis from rendered frames of the head (the default scene of render-scan).
void calibrate_head(const std::string& dir) {
  const std::string c = cdpr_exe();
  ASSERT_EQ(run(c + " sim render-scan --board --out " + dir + "/board").exit_code, 0);
  ASSERT_EQ(run(c + " scan calibrate-plane --board 13x9 --square-mm 2.5 --out " + dir + "/plane.yaml " + dir +
                "/board/board.png").exit_code, 0);
  ASSERT_EQ(run(c + " sim render-scan --solid cylinder --sections 1 --views 8 --first-offset-mm 12 --speckle 0.15 "
                "--noise-dn 1.5 --out " + dir + "/cyl").exit_code, 0);
  const RunResult axis = run(c + " scan calibrate-axis --plane " + dir + "/plane.yaml --plan " + dir +
                             "/cyl/PLAN.csv --radius-mm 21.5 --out " + dir + "/axis.yaml " + dir + "/cyl/*.png");
  ASSERT_EQ(axis.exit_code, 0) << axis.err;
}

// scan.csv's columns by name, per row.
std::vector<std::map<std::string, std::string>> read_scan_csv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) head.push_back(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::map<std::string, std::string> r;
    std::stringstream ss(line);
    for (std::size_t i = 0; i < head.size() && std::getline(ss, line, ','); ++i) r[head[i]] = line;
    rows.push_back(r);
  }
  return rows;
}

// The scan folder through scan::reconstruct_scan, each section against the true outline.
void check_reconstruction(const std::string& dir, const std::string& out) {
  auto plane = scan::parse_plane_yaml(read_text(dir + "/plane.yaml"));
  auto axis = scan::parse_axis_yaml(read_text(dir + "/axis.yaml"));
  auto plan = scan::parse_plan_csv(read_text(out + "/PLAN.csv"));
  ASSERT_TRUE(plane && axis && plan);
  std::vector<cv::Mat> mats;
  std::vector<scan::ScanImage> images;
  for (const auto& e : *plan) mats.push_back(cv::imread(out + "/" + e.image, cv::IMREAD_GRAYSCALE));
  for (std::size_t i = 0; i < plan->size(); ++i) {
    ASSERT_FALSE(mats[i].empty()) << (*plan)[i].image;
    images.push_back({PlaneView{mats[i].data, mats[i].cols, mats[i].rows, static_cast<int>(mats[i].step)}, (*plan)[i]});
  }
  auto rec = scan::reconstruct_scan(images, *plane, *axis);
  ASSERT_TRUE(rec) << rec.error().message;
  ASSERT_EQ(rec->sections.size(), 3u);
  sim::ScanSolid solid;
  solid.kind = sim::ScanSolid::Kind::connector;
  for (const auto& sec : rec->sections) {
    const auto truth = solid.section(sec.offset_mm);
    double sum2 = 0, max_d = 0, corner = 0;
    for (const V2& p : sec.profile.profile) {
      const double d = scan::distance_to_polygon(p, truth);
      sum2 += d * d;
      max_d = std::max(max_d, d);
    }
    for (const V2& c : solid.corners(sec.offset_mm)) corner = std::max(corner, scan::distance_to_polygon(c, sec.profile.profile));
    const double rms = std::sqrt(sum2 / static_cast<double>(sec.profile.profile.size()));
    std::printf("[ measured ] robot scan, section %.3f mm: profile to truth RMS %.4f max %.4f mm, corners max %.4f mm, "
                "%d harmonics\n", sec.offset_mm, rms, max_d, corner, sec.profile.efd.harmonics());
    EXPECT_LE(rms, 0.03) << sec.offset_mm;
    EXPECT_LE(max_d, 0.1) << sec.offset_mm;
    EXPECT_LE(corner, 0.1) << sec.offset_mm;
  }
}

// `cdpr ctl ARGS` must be refused locally: exit 2, one line on stderr, nothing sent.
void expect_refused_locally(const std::string& url, const std::string& args, const std::string& says) {
  const CtlResult r = ctl(url, args);
  EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
  EXPECT_EQ(lines(r.err), 1) << args << ": " << r.err;
  EXPECT_NE(r.err.find(says), std::string::npos) << args << ": " << r.err;
}

void write_plan(const std::string& path, const std::vector<double>& offsets, int views) {
  std::vector<scan::PlanEntry> plan;
  for (std::size_t k = 0; k < offsets.size(); ++k) {
    for (int j = 0; j < views; ++j) {
      char name[32];
      std::snprintf(name, sizeof name, "scan_%03zu_%02d.png", k, j);
      plan.push_back({name, offsets[k], 360.0 * j / views});
    }
  }
  write_text(path, scan::format_plan_csv(plan));
}

TEST(DaemonScan, ScansTheConnectorOnTheSimulatedRobotAndReconstructsIt) {
  const ClosedLoopTurn turn;  // a closed-loop run of its own: not alongside the others
  const std::string dir = testing::TempDir() + "/daemon_scan";
  fs::remove_all(dir);
  fs::create_directories(dir);
  calibrate_head(dir);
  // Sections on both sides of the step (16.5 mm) and away from it.
  write_plan(dir + "/plan.csv", {6.0, 12.0, 18.0}, 8);
  const std::string url = test_lcm_url();
  ChildProcess daemon({servod_exe(), "--config", CDPR_SOURCE_DIR "/config/sim.yaml", "--lcm-url", url, "--state-dir", dir},
                      {}, dir + "/servod.log");
  ASSERT_TRUE(wait_for_daemon(url, 60)) << daemon.log();

  // Bad plans and arguments: one line, exit 2, nothing sent.
  write_text(dir + "/bad_row.csv", "image,offset_mm,angle_deg\na.png,3,zero\n");
  write_text(dir + "/empty.csv", "image,offset_mm,angle_deg\n");
  fs::create_directories(dir + "/full");
  write_text(dir + "/full/x.txt", "x");
  expect_refused_locally(url, "scan " + dir + "/missing.csv --out " + dir + "/o", "missing.csv");
  expect_refused_locally(url, "scan " + dir + "/bad_row.csv --out " + dir + "/o", "line 2");
  expect_refused_locally(url, "scan " + dir + "/empty.csv --out " + dir + "/o", "no images");
  expect_refused_locally(url, "scan " + dir + "/plan.csv --out " + dir + "/full", "not empty");
  expect_refused_locally(url, "scan " + dir + "/plan.csv", "--out");
  expect_refused_locally(url, "goto 400 450 --out " + dir + "/o", "scan only");

  ASSERT_EQ(ctl(url, "--wait home").exit_code, 0) << daemon.log();
  const CtlResult s = ctl(url, "--wait --wait-timeout-s 400 scan " + dir + "/plan.csv --out " + dir + "/out");
  ASSERT_EQ(s.exit_code, 0) << s.err << s.ack.dump() << daemon.log();
  const auto section_errors = s.ack.value("error_mm", std::vector<double>{});
  EXPECT_EQ(section_errors.size(), 3u) << s.ack.dump();
  std::printf("[ measured ] robot scan: 24 views in %.1f s; camera-measured minus nominal section offsets %s mm\n",
              s.ack.value("elapsed_s", 0.0), nlohmann::json(section_errors).dump().c_str());
  EXPECT_FALSE(fs::exists(dir + "/.out.partial"));

  // The camera-measured section offsets against the simulator's truth of the same views.
  const auto rows = read_scan_csv(dir + "/out/scan.csv");
  ASSERT_EQ(rows.size(), 24u);
  double worst_offset = 0, worst_angle = 0, worst_lateral = 0, largest_lateral = 0;
  for (const auto& r : rows) {
    worst_lateral = std::max(worst_lateral, std::abs(std::stod(r.at("lateral_mm")) - std::stod(r.at("true_lateral_mm"))));
    largest_lateral = std::max(largest_lateral, std::abs(std::stod(r.at("true_lateral_mm"))));
    worst_offset = std::max(worst_offset, std::abs(std::stod(r.at("measured_offset_mm")) - std::stod(r.at("true_offset_mm"))));
    worst_angle = std::max(worst_angle, std::abs(std::stod(r.at("angle_deg")) - std::stod(r.at("true_angle_deg"))));
  }
  std::printf("[ measured ] robot scan: camera-measured section offset vs true max %.4f mm, distance off the axis line "
              "vs true max %.4f mm (true up to %.4f mm), rotary angle vs plan max %.4f deg\n",
              worst_offset, worst_lateral, largest_lateral, worst_angle);
  EXPECT_LE(worst_offset, 0.05);
  EXPECT_LE(worst_lateral, 0.05);
  EXPECT_LE(worst_angle, 0.02);
  check_reconstruction(dir, dir + "/out");
  const RunResult rec = run(cdpr_exe() + " scan reconstruct --plane " + dir + "/plane.yaml --axis " + dir +
                            "/axis.yaml --plan " + dir + "/out/PLAN.csv --out " + dir + "/rec " + dir + "/out/*.png");
  EXPECT_EQ(rec.exit_code, 0) << rec.err;
  EXPECT_TRUE(fs::exists(dir + "/rec/mesh.stl"));

  // Stopped halfway: the ack says so and neither the folder nor its hidden sibling is left.
  const std::string rc = dir + "/stopped.rc";
  std::string background = cdpr_exe();
  background.append(" ctl --lcm-url '").append(url).append("' --wait --wait-timeout-s 400 scan ").append(dir);
  background.append("/plan.csv --out ").append(dir).append("/out2 > ").append(dir).append("/stopped.json 2>/dev/null");
  run("(" + background + "; echo $? > " + rc + ") > /dev/null 2>&1 &");
  const std::string partial = dir + "/.out2.partial";
  int written = 0;
  for (int i = 0; i < 600 && written < 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    written = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(partial, ec)) written += e.path().extension() == ".png";
  }
  ASSERT_GE(written, 3) << daemon.log();
  const CtlResult busy = ctl(url, "goto 400 450");
  EXPECT_EQ(busy.exit_code, 1);
  EXPECT_NE(busy.ack.value("reason", std::string()).find("scanning"), std::string::npos) << busy.ack.dump();
  EXPECT_EQ(ctl(url, "stop").exit_code, 0);
  for (int i = 0; i < 300 && !fs::exists(rc); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(rc));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(read_text(rc), "1\n");
  EXPECT_NE(read_text(dir + "/stopped.json").find("stopped"), std::string::npos) << read_text(dir + "/stopped.json");
  EXPECT_FALSE(fs::exists(dir + "/out2"));
  EXPECT_FALSE(fs::exists(partial));

  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(30), 0) << daemon.log();
}

// A bad scan: section is refused at start-up with one line naming the key, exit 2.
TEST(DaemonScan, BadScanConfigIsOneLineAndExit2) {
  const std::string dir = testing::TempDir() + "/daemon_scan_config";
  fs::create_directories(dir);
  const std::string base = read_text(CDPR_SOURCE_DIR "/config/sim.yaml");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"scan:\n  rotary_axis: A\n", "scan.rotary_axis"},
      {"scan:\n  rotary_axis: BB\n", "scan.rotary_axis"},
      {"scan:\n  axis_direction: [0, 0]\n", "scan.axis_direction"},
      {"scan:\n  sim_solid: cube\n", "scan.sim_solid"},
      {"scan:\n  settle_s: -1\n", "scan.settle_s"},
      {"scan:\n  capture: " + dir + "/no_such_folder\n", "scan.capture"},
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const std::string cfg = dir + "/bad" + std::to_string(i) + ".yaml";
    write_text(cfg, base + "\n" + bad[i].first);
    const RunResult r = run(servod_exe() + " --config " + cfg + " --lcm-url '" + test_lcm_url() + "'");
    EXPECT_EQ(r.exit_code, 2) << bad[i].first << r.err;
    EXPECT_EQ(lines(r.err), 1) << bad[i].first << r.err;
    EXPECT_NE(r.err.find(bad[i].second), std::string::npos) << bad[i].first << r.err;
  }
}

}  // namespace
}  // namespace cdpr::test
