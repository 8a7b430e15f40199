#include "cdpr/runtime/daemon.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <random>
#include <thread>

#include "cdpr/calib/camera_file.hpp"
#include "cdpr/io/frame_files.hpp"
#include "cdpr/io/grbl_link.hpp"
#include "cdpr/io/v4l2_camera.hpp"
#include "cdpr/sim/grbl_sim.hpp"
#include "cdpr/sim/sim_robot.hpp"
#include "daemon_impl.hpp"
#include "sim_camera_wiring.hpp"
#include "single_instance.hpp"

namespace cdpr::runtime {

namespace {

// 63 random bits from the kernel (std::random_device reads getrandom/urandom), never 0.
std::int64_t new_instance_id() {
  std::random_device rd;
  const std::uint64_t v = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  return static_cast<std::int64_t>(v >> 1) | 1;
}

Result<std::unique_ptr<io::FrameSource>> open_source(Daemon::Impl& d) {
  const CaptureConfig& c = d.cfg.capture;
  if (c.source == "files") {
    if (c.files_path.empty()) return fail("capture.files.path is empty (capture.source is files)");
    auto f = io::FrameFiles::open(c.files_path, io::FrameFilesOptions{c.files_rate_hz, c.files_loop});
    if (!f) return fail(f.error().message);
    return std::unique_ptr<io::FrameSource>(std::move(*f));
  }
  if (c.source == "v4l2") {
    const io::V4l2Options o = io::v4l2_options(c);
    // Runs at start and on every reopen (capture thread): a control the camera refused or
    // rounded is said once per open, on stderr (the journal).
    auto opener = [o]() -> Result<std::unique_ptr<io::FrameSource>> {
      auto cam = io::V4l2Camera::open(o);
      if (!cam) return fail(cam.error().message);
      if (const std::string p = (*cam)->control_problems(); !p.empty()) {
        std::fprintf(stderr, "cdpr-servod: camera controls: %s\n", p.c_str());
      }
      return std::unique_ptr<io::FrameSource>(std::move(*cam));
    };
    // A camera missing at start is not fatal either: the source keeps trying with back-off.
    return std::unique_ptr<io::FrameSource>(std::make_unique<io::ReopeningSource>(
        opener, io::Backoff(c.reopen_initial_s, c.reopen_factor, c.reopen_max_s), c.frame_timeout_s));
  }
  if (c.source == "sim") {
    if (!d.sim_robot || !d.sim_board) return fail("capture.source sim needs the simulated board (board.port: sim)");
    return make_sim_camera_source(d);
  }
  return fail("capture.source: unknown source '" + c.source + "'");
}

// The rule after a restart is the one after a reconnect: a board in alarm at position 0 has
// reset (power-up), anything else kept the robot's position, which the controller adopts.
std::string start_note(Daemon::Impl& d) {
  const control::LinkSnapshot& s = d.link->snapshot();
  bool at_zero = true;
  for (double v : s.reported_axis_mm) at_zero = at_zero && v == 0.0;
  const io::GrblBoardInfo& info = d.link->info();
  if (info.started_in_alarm && at_zero) return "board found after a reset (in alarm at position 0): not homed";
  if (info.reset_in_motion_on_startup) {
    return "board was reset while it moved (ALARM:3): its position may be off, adopted, " +
           board_pose_text(*d.model, s) + "; home before trusting it";
  }
  const char* how = info.held_motion_on_startup ? "board found still moving: held to rest, position adopted, "
                                                : "board found: position adopted, ";
  return how + board_pose_text(*d.model, s);
}

}  // namespace

Eigen::Vector2d sim_true_pose(Daemon::Impl& d) {
  const sim::SimSteps board = d.sim_board->position_steps();
  MotorSteps steps{};
  for (int i = 0; i < kCables; ++i) {
    const char letter = d.cfg.board.axis_letters[static_cast<std::size_t>(i)];
    steps[static_cast<std::size_t>(i)] = board[static_cast<std::size_t>(grbl_axis_index(letter))];
  }
  // Callers: the camera and the lcm thread; each keeps its previous pose as its first guess.
  static thread_local Eigen::Vector2d guess = d.sim_robot->truth().home_mm();
  const double t_s = static_cast<double>(io::monotonic_now_ns() - d.sim_start_ns) * 1e-9;
  const sim::SimRobotPose p = d.sim_robot->pose_for_steps(steps, guess, t_s);
  guess = p.pose_mm;
  return p.pose_mm;
}

Daemon::Impl::Impl(const Config& c, const DaemonOptions& o) : cfg(c), options(o), instance_id(new_instance_id()) {}

Daemon::Impl::~Impl() = default;

namespace {

// The simulated board gets the scan's rotary axis (and the axes before it): a turntable of 100
// steps/deg, 14400 deg/min, 1440 deg/s^2.
void add_sim_rotary_axis(const ScanConfig& scan, sim::GrblSimOptions& so) {
  const int axis = grbl_axis_index(scan.rotary_axis);
  if (axis < 0 || axis >= sim::kSimMaxAxes) return;
  so.axes = std::max(so.axes, axis + 1);
  so.settings.emplace_back(100 + axis, 100.0);
  so.settings.emplace_back(110 + axis, 14400.0);
  so.settings.emplace_back(120 + axis, 1440.0);
}

// The rotary axis on the link and the head camera (scan.capture). A board without the rotary
// axis, or capture sim with a real board, only disables `scan` (a robot need not scan); a
// capture folder or device that cannot be opened is a start-up error.
Result<void> open_scan(Daemon::Impl& d) {
  const ScanConfig& scan = d.cfg.scan;
  if (auto r = d.link->set_rotary_axis(scan.rotary_axis); !r) {
    std::fprintf(stderr, "cdpr-servod: scan: %s: scan commands will fail\n", r.error().message.c_str());
  }
  if (scan.capture != "sim") {
    auto c = open_scan_capture(scan.capture);
    if (!c) return fail(c.error().message);
    d.scan_capture = std::move(*c);
    return {};
  }
  if (!d.sim_board || !d.sim_robot) {
    std::fprintf(stderr, "cdpr-servod: scan: scan.capture sim needs the simulated board (board.port: sim): scan is off\n");
    return {};
  }
  const auto axis = static_cast<std::size_t>(grbl_axis_index(scan.rotary_axis));
  Daemon::Impl* impl = &d;
  d.scan_capture = sim_scan_capture(
      scan, [impl] { return sim_true_pose(*impl); }, [impl, axis] { return impl->sim_board->position_mm()[axis]; });
  return {};
}

}  // namespace

void name_this_thread(const char* name) { pthread_setname_np(pthread_self(), name); }

void raise_priority(const char* thread, int priority) {
  if (priority <= 0) return;
  sched_param p{};
  p.sched_priority = priority;
  if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); e != 0) {
    std::fprintf(stderr, "cdpr-servod: warning: SCHED_FIFO %d for the %s thread refused (%s); normal scheduling\n",
                 priority, thread, std::strerror(e));
  }
}

void lower_this_threads_priority() {
  const auto tid = static_cast<id_t>(gettid());
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, tid);
  if (errno == 0) (void)setpriority(PRIO_PROCESS, tid, std::min(nice + 10, 19));
}

void Daemon::Impl::join_all() {
  for (std::thread* t : {&control_thread, &capture_thread, &vision_thread, &link_thread, &lcm_thread, &image_thread}) {
    if (t->joinable()) t->join();
  }
}

Daemon::Daemon(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Daemon::~Daemon() {
  if (impl_) shutdown(5.0);
}

Result<std::unique_ptr<Daemon>> Daemon::create(const Config& cfg, const DaemonOptions& options) {
  auto d = std::make_unique<Impl>(cfg, options);
  auto model = RobotModel::create(cfg.robot, cfg.drives);
  if (!model) return fail("robot model: " + model.error().message);
  d->model = *model;
  for (int i = 0; i < kCables; ++i) {
    const char letter = cfg.board.axis_letters[static_cast<std::size_t>(i)];
    if (grbl_axis_index(letter) < 0) {
      return fail(std::string("board.axis_letters: unknown axis '") + letter + "'");
    }
  }

  // One daemon per robot, checked before anything reaches the board.
  if (!options.state_dir.empty()) {
    auto lock = lock_state_dir(options.state_dir, d->instance_id, options.lcm_url);
    if (!lock) return fail(lock.error().message);
    d->state_lock.emplace(std::move(*lock));
  }
  if (auto r = check_lcm_url_unused(options.lcm_url, 0.5); !r) return fail(r.error().message);

  auto bus = io::open_lcm_bus(options.lcm_url);
  if (!bus) return fail("LCM " + options.lcm_url + ": " + bus.error().message);
  d->bus = std::move(*bus);

  BoardConfig board = cfg.board;
  if (board.port == "sim") {
    auto robot = sim::SimRobot::create(sim_nominal_robot(cfg), sim_nominal_drives(cfg), cfg.sim);
    if (!robot) return fail("simulated robot: " + robot.error().message);
    d->sim_robot = std::make_unique<sim::SimRobot>(std::move(*robot));
    d->sim_start_ns = io::monotonic_now_ns();
    sim::GrblSimOptions so = sim::grbl_sim_options(cfg.sim.board, &*d->model, &cfg.board);
    so.seed = cfg.sim.seed;
    add_sim_rotary_axis(cfg.scan, so);
    auto sim = sim::GrblSim::start(so);
    if (!sim) return fail("simulated board: " + sim.error().message);
    d->sim_board = std::move(*sim);
    board.port = d->sim_board->port_path();
  }
  auto link = io::GrblLink::connect(board, cfg.control);
  if (!link) return fail("board " + board.port + ": " + link.error().message);
  d->link = std::move(*link);
  if (auto r = d->link->remember_settings(); !r) return fail("board " + board.port + ": " + r.error().message);
  d->link_start_note = start_note(*d);
  std::fprintf(stderr, "cdpr-servod: %s\n", d->link_start_note.c_str());
  d->link_status.set("ok");

  if (auto r = open_scan(*d); !r) return fail(r.error().message);

  auto source = open_source(*d);
  if (!source) return fail("camera: " + source.error().message);
  d->source = std::move(*source);
  d->camera_text.set("ok");

  std::optional<vision::CameraIntrinsics> intrinsics;
  if (!cfg.camera.intrinsics_file.empty()) {
    auto in = calib::load_camera_intrinsics(cfg.camera.intrinsics_file);
    if (!in) return fail(in.error().message);
    intrinsics = *in;
  }
  auto det = vision::LandmarkDetector::create(cfg.vision, intrinsics);
  if (!det) return fail("vision: " + det.error().message);
  d->detector.emplace(std::move(*det));

  auto pool = io::FramePool::create(cfg.capture.buffers, std::max(cfg.capture.width_px, 1920),
                                    std::max(cfg.capture.height_px, 1080));
  if (!pool) return fail("frame pool: " + pool.error().message);
  d->pipe = std::make_unique<Pipeline>(std::move(*pool), 1.0 / cfg.control.loop_rate_hz);
  if (cfg.lcm.image_rate_hz > 0) {
    d->image_tap = std::make_unique<ImageTap>(cfg.lcm.image_rate_hz, d->pipe->pool->buffer(0).max_width_px(),
                                              d->pipe->pool->buffer(0).max_height_px());
  }
  return std::unique_ptr<Daemon>(new Daemon(std::move(d)));
}

Result<void> Daemon::start() {
  Impl& d = *impl_;
  if (d.control_thread.joinable()) return fail("daemon already started");
  d.start_ns = io::monotonic_now_ns();
  d.lcm_thread = std::thread([&d] { d.run_telemetry(); });
  d.link_thread = std::thread([&d] { d.run_link(); });
  d.control_thread = std::thread([&d] { d.run_control(); });
  d.vision_thread = std::thread([&d] { d.run_vision(); });
  d.capture_thread = std::thread([&d] { d.run_capture(); });
  if (d.image_tap) d.image_thread = std::thread([&d] { d.run_image(); });
  return {};
}

void Daemon::shutdown(double timeout_s) {
  Impl& d = *impl_;
  if (!d.control_thread.joinable() && !d.lcm_thread.joinable()) return;
  // The control thread stops the motion, waits for the board to come to rest, then ends; the
  // others keep running meanwhile (the link thread carries out the stop, lcm reports it).
  d.shutdown_requested.store(true);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!d.control_done.load() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  d.stop_control.store(true);
  if (d.control_thread.joinable()) d.control_thread.join();
  d.stop_pipeline.store(true);
  d.pipe->frames_ready.fetch_add(1);
  d.pipe->frames_ready.notify_all();
  d.join_all();
}

std::uint64_t Daemon::control_heartbeat() const { return impl_->pipe->heartbeat.load(std::memory_order_relaxed); }

std::string Daemon::status_line() const {
  const Impl& d = *impl_;
  std::string s = to_string(static_cast<control::Mode>(d.pipe->mode.load()));
  s.append(", ");
  s.append(std::to_string(d.pipe->frames_processed.load())).append(" frames measured, camera ");
  s.append(d.camera_text.get()).append(", link ").append(d.link_status.get());
  return s;
}

std::string Daemon::sim_port() const { return impl_->sim_board ? impl_->sim_board->port_path() : std::string(); }

}  // namespace cdpr::runtime
