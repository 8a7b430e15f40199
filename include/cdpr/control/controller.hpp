// The daemon's control-thread brain: the mode state machine (idle, calibrating, homing, moving,
// holding, fault) over the motion loop, the camera-in-the-loop homing, the visual correction of
// paths and the calibration sequence. Pure logic behind the MotionLink seam (the moteus / PX4
// pattern: a pure controller, a module that drives it): tick() takes the time, the latest camera
// measurement and the outcomes of earlier requests, and returns the status and *requests* for
// work it must not do itself (the geometry solve, file writes). It never touches files, threads
// or clocks; runtime/ (ControlStage, ControllerWorker) carries the requests out.
//
// Commands are validated when submitted (wrong mode, outside the workspace, malformed: refused
// with a reason, nothing moves); a motion command plans its whole path first, so an infeasible
// path is refused as a whole. Homing and calibration measure at rest after every move: frames
// taken since the move ended count once they agree within their noise (settle detection,
// servo.settle_tolerance_sigma), as many as servo.measurement_sigma_mm needs, at most
// servo.frames_per_measurement; frames after servo.settle_s count in any case.
//
// Threads: every method on the control thread. tick() does not allocate while streaming or
// measuring; submit() plans (allocates).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "cdpr/calib/calibration_options.hpp"
#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/control/control_options.hpp"
#include "cdpr/control/homing.hpp"
#include "cdpr/control/motion_link.hpp"
#include "cdpr/control/motion_loop.hpp"
#include "cdpr/control/motion_options.hpp"
#include "cdpr/control/rest_measurement.hpp"
#include "cdpr/control/servo_options.hpp"
#include "cdpr/control/trajectory.hpp"
#include "cdpr/control/visual_servo.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::control {

enum class Mode { idle, calibrating, homing, moving, verifying, holding, fault };
const char* to_string(Mode m);

enum class CommandKind { home, go_to, line, circle, square, path, stop, estop, clear, calibrate, verify, scan };
const char* to_string(CommandKind k);

/// verify: poses when the command names none, and at most (one error each in HomingReport).
inline constexpr int kDefaultVerifyPoses = 30;
inline constexpr int kMaxVerifyPoses = Homing::kMaxIterations;

struct ControllerCommand {
  std::int64_t id = 0;
  CommandKind kind = CommandKind::stop;
  /// goto X Y | line X1 Y1 X2 Y2 | circle CX CY R | square CX CY SIDE | path | calibrate [N] |
  /// verify [N [SEED]] | scan; every motion command but calibrate and verify may end with a SPEED,
  /// mm/s (command_speed_mm_s()).
  std::vector<double> args;
  /// path: the polyline CSV file; scan: the plan CSV file and the output folder, a line each
  /// (scan_command_text()).
  std::string text;
  /// path: the polyline read from `text` by load_path_points() (off the control thread), or
  /// why it could not be read. scan: per plan row its section offset (mm) and view angle (deg),
  /// read by the daemon's lcm thread (runtime/scan_sequencer.hpp).
  std::vector<Eigen::Vector2d> points;
  std::string points_error;
};

/// Builds a command from its name and arguments (as `cdpr ctl` and CDPR_COMMAND carry them);
/// a malformed one (unknown name, wrong argument count, non-finite numbers) is an Error.
Result<ControllerCommand> parse_command(std::int64_t id, std::string_view name, std::span<const double> args,
                                        std::string_view text);

/// The speed a motion command asks for (its optional last number), mm/s; none: the configured
/// motion.max_speed_mm_s. Larger than that is refused when submitted.
std::optional<double> command_speed_mm_s(const ControllerCommand& cmd);

/// A scan command's text: the plan file and the output folder, a line each.
std::string scan_command_text(std::string_view plan_path, std::string_view out_dir);
/// The plan file and the output folder of a scan command's text; an Error when it is not two
/// non-empty lines.
Result<std::pair<std::string, std::string>> split_scan_command_text(std::string_view text);

/// A path command's file into cmd.points (or cmd.points_error); other commands are left alone.
/// File I/O: the caller's thread (the daemon's telemetry thread), never the control thread.
void load_path_points(ControllerCommand& cmd);

struct CommandAck {
  std::int64_t id = 0;
  bool accepted = false;
  std::string reason;  ///< why refused (empty when accepted)
  /// Not answered yet (a clear waiting for the board): Controller::take_deferred_ack() gives the
  /// answer on a later tick.
  bool deferred = false;
};

/// The latest camera measurement of the effector (from the vision thread's triple buffer).
struct EffectorMeasurement {
  std::uint64_t generation = 0;  ///< increases with every processed frame
  double frame_time_s = 0;       ///< capture time, same monotonic clock as tick()'s now_s
  bool found = false;
  Eigen::Vector2d pose_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d sigma_mm = Eigen::Vector2d::Zero();
};

/// One homing run, like the starting paper's table: error after each measurement. A goto's checks
/// at rest fill it the same way, and a verification with each pose's landing error (-1: the
/// camera did not see the effector there).
struct HomingReport {
  int iterations = 0;
  std::array<double, Homing::kMaxIterations> error_mm{};
};

/// Where a calibration's time went (wall time of the control loop, s): what makes it faster
/// or slower is seen here, not guessed.
struct CalibrationTiming {
  double travel_s = 0;   ///< moving between poses, and home at the end
  double cable_s = 0;    ///< cable moves into the hanging and pulled states
  double rest_s = 0;     ///< waiting for, and averaging, frames at rest
  double solve_s = 0;    ///< the geometry solve and writing the calibration file
  double other_s = 0;    ///< anything else (between phases)
  int moves = 0;         ///< travel moves started
  int cable_moves = 0;   ///< cable moves started
  int measurements = 0;  ///< measurements at rest taken (found or not)
  int frames = 0;        ///< frames those measurements averaged
  double total_s() const { return travel_s + cable_s + rest_s + solve_s + other_s; }
};

/// One line: "58.2 s: travel 20.1 s (31 moves), cable moves 12.0 s (60), at rest 20.3 s
/// (60 measurements, 212 frames), solve 5.8 s, other 0.0 s".
std::string describe(const CalibrationTiming& t);

struct ControllerStatus {
  Mode mode = Mode::idle;
  bool homed = false;                 ///< homing succeeded since start-up / the last reset
  std::int64_t active_id = 0;         ///< command being executed (0: none)
  std::int64_t finished_id = 0;       ///< last command that ended
  bool finished_ok = false;
  std::string finished_reason;        ///< why the last command failed (assigned when it ends)
  std::string fault_reason;           ///< while in fault
  Eigen::Vector2d planned_mm = Eigen::Vector2d::Zero();    ///< where the plan says the effector is
  Eigen::Vector2d commanded_mm = Eigen::Vector2d::Zero();  ///< planned + correction (model frame)
  Eigen::Vector2d correction_mm = Eigen::Vector2d::Zero();
  bool measured_valid = false;
  Eigen::Vector2d measured_mm = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_sigma_mm = Eigen::Vector2d::Zero();
  double measurement_age_s = 0;       ///< now - capture time of the latest measurement used
  std::uint64_t measurement_generation = 0;
  MotorSteps commanded_steps{};
  HomingReport homing;
  int calibration_pose = 0;           ///< poses measured so far in a calibration
  int calibration_poses = 0;
  double calibration_change_mm = 0;   ///< largest anchor change of the last calibration
  std::uint64_t calibration_generation = 0;  ///< increases when a calibration is applied
  CalibrationTiming calibration_timing;  ///< of the running or last calibration
};

/// The geometry solve a calibration ends with (Ceres: tens of milliseconds to seconds, so never
/// on the control thread): calib::calibrate_geometry(robot, drives, calibration, samples).
struct SolveRequest {
  std::uint64_t id = 0;
  RobotConfig robot;
  DrivesConfig drives;
  CalibrationConfig calibration;
  std::vector<calib::CalibrationSample> samples;
};

/// Replace `path` with `contents` atomically (core/atomic_file.hpp; fsync: never on the control
/// thread).
struct FileWriteRequest {
  std::uint64_t id = 0;
  std::string path;
  std::string contents;
};

/// What tick() asks its driver to do; empty on almost every tick. A driver carries out `samples`
/// before `calibration` (the calibration file is the one that says a calibration happened).
struct ControllerRequests {
  std::optional<SolveRequest> solve;            ///< answer: ControllerInput::solved
  std::optional<FileWriteRequest> samples;      ///< the recorded samples CSV; no answer wanted
  std::optional<FileWriteRequest> calibration;  ///< answer: ControllerInput::calibration_written
  bool empty() const { return !solve && !samples && !calibration; }
};

template <class T>
struct RequestOutcome {
  std::uint64_t id = 0;  ///< the request's id (outcomes of abandoned requests are ignored)
  Result<T> result;
};

/// Everything tick() reads. An outcome is handed in once, on any tick after the request.
struct ControllerInput {
  double now_s = 0;  ///< monotonic seconds, the capture clock
  EffectorMeasurement latest;
  std::optional<RequestOutcome<calib::GeometryCalibration>> solved;
  /// The applied calibration's model is used only once its file is written.
  std::optional<RequestOutcome<void>> calibration_written;
};

struct ControllerOutput {
  const ControllerStatus& status;
  ControllerRequests requests;  ///< made since the last tick (by submit() too)
};

/// The config sections the controller reads (config/config.hpp: controller_options(cfg)).
struct ControllerOptions {
  MotionConfig motion;
  ServoConfig servo;
  ControlConfig control;
  CalibrationConfig calibration;
};

class Controller {
 public:
  /// `calibration_out` is where an applied calibration is to be written; empty: keep it in
  /// memory only. `samples_out` likewise for the recorded samples CSV.
  Controller(const ControllerOptions& cfg, RobotModel model, MotionLink& link, std::string calibration_out = "",
             std::string samples_out = "");
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  CommandAck submit(const ControllerCommand& cmd, double now_s);
  /// One control period. No allocation while streaming or measuring.
  [[nodiscard]] ControllerOutput tick(const ControllerInput& in);

  const ControllerStatus& status() const { return status_; }
  /// The answer to a command submit() deferred, once, after the tick() that has it.
  std::optional<CommandAck> take_deferred_ack() { return std::exchange(deferred_ack_, std::nullopt); }
  const RobotModel& model() const { return model_; }
  /// A calibration made elsewhere (the drift monitor's self-calibration), applied now if the
  /// robot is at rest with no command running: the model is replaced (the motors stay where they
  /// are), the generation increases and the file is written in the background. Returns false,
  /// changing nothing, while busy (the caller offers it again on a later tick) or when the
  /// result is unusable.
  bool adopt_calibration(const calib::GeometryCalibration& calibration);
  /// The last geometry calibration run (applied or not).
  const std::optional<calib::GeometryCalibration>& last_calibration() const { return last_calibration_; }
  const MotionLoop& motion() const { return loop_; }

 private:
  enum class Phase { none, streaming, settling, measuring, solving, writing };

  CommandAck submit_immediate(const ControllerCommand& cmd, double now_s);  ///< stop, estop, clear
  /// The answer to clear `id` once the link's clear has ended.
  CommandAck clear_ended(std::int64_t id);
  std::int64_t clear_id_ = 0;  ///< the clear whose link clear is running (0: none)
  std::optional<CommandAck> deferred_ack_;
  /// The path a motion command asks for, planned from `from` (calibrate: to its first pose).
  Result<Path> plan_command(const ControllerCommand& cmd, const Eigen::Vector2d& from);
  Result<void> start_job(const ControllerCommand& cmd, const Path& path, bool will_servo, double now_s);
  /// Plans `path` at the job's speed (the command's SPEED, else motion.max_speed_mm_s) and
  /// starts streaming it.
  Result<void> start_move(const Path& path, double now_s);
  /// One straight move in cable space to `target` (calibration's hanging and pulled states, which
  /// are no pose of the model), at a gentle cable speed; ends in after_move() like a path.
  Result<void> start_cable_move(const MotorSteps& target, double now_s);
  /// Calibration: the motor steps of the current pose with the lower cables moved by `delta_mm`
  /// (positive pays out).
  MotorSteps lower_cables_moved(double delta_mm) const;
  /// Cable i is a lower one (anchor below the anchors' mean height): paid out to hang.
  bool lower_cable(int i) const;
  /// The lower cables' offset from the model a calibration travel arrives with: -pull with
  /// hanging states (the pulled state is measured on arrival), else 0.
  double arrival_offset_mm() const;
  /// Adds to the lower cables of `segments` an offset going linearly in time from `from_mm` to
  /// `to_mm`: a calibration travel leaves one pose's hanging state and arrives at the next pose
  /// pulled, with no separate cable moves (nor their stops) in between.
  void ramp_lower_cables(std::vector<CableSegment>& segments, double from_mm, double to_mm) const;
  void stream_tick(double now_s);
  /// The move streaming ended (done, stopped, fault): what comes next.
  void check_move_ended(double now_s);
  void finish(bool ok, std::string reason);
  void enter_fault(std::string reason);
  void begin_measurement(double now_s);
  bool collect_measurement(const EffectorMeasurement& m, double now_s, Eigen::Vector2d& mean, double& sigma);
  void after_move(double now_s);
  void after_measurement(const Eigen::Vector2d& mean, double sigma, bool found, double now_s);
  void homing_measured(const Eigen::Vector2d& mean, double sigma, bool found, double now_s);
  void calibration_measured(const Eigen::Vector2d& mean, double sigma, bool found, double now_s);
  void verification_measured(const Eigen::Vector2d& mean, bool found, double now_s);
  void refresh_corrections();
  void measure_tick(const EffectorMeasurement& m, double now_s);
  void on_solved(const Result<calib::GeometryCalibration>& result);
  void on_written(const Result<void>& result);
  void apply_calibration(RobotModel estimate);
  void sync_pose_from_board();
  Result<void> check_can_move() const;

  /// Board axis positions for motor steps with the board's steps/mm ($100-$103, written from the
  /// model the controller started with). An applied calibration changes the model's winding
  /// diameters, not the board's settings: grbl converts axis mm to steps with its own, so the
  /// controller keeps talking in those (else every target would be off by the diameter change).
  std::array<double, kCables> board_axis_mm(const MotorSteps& steps) const;
  MotorSteps board_steps(const std::array<double, kCables>& axis_mm) const;
  /// Re-expresses the trajectory's segments on the board's axis grid (same steps), with feeds.
  void to_board_axes(std::vector<CableSegment>& segments) const;

  ControllerOptions cfg_;
  RobotModel model_;
  std::array<double, kCables> board_steps_per_mm_{};
  MotionLink& link_;
  MotionLoop loop_;
  VisualServo servo_;
  std::string calibration_out_;
  std::string samples_out_;
  ControllerStatus status_;
  Phase phase_ = Phase::none;

  // Current move.
  std::optional<Trajectory> trajectory_;
  std::vector<CableSegment> trajectory_segments_;  ///< the plan on the board's axis grid
  std::vector<CableSegment> segments_;       ///< corrected copy streamed to the board
  std::vector<Eigen::Vector2d> applied_correction_;
  bool servo_during_move_ = false;
  MotionConfig job_motion_;  ///< motion limits of the current job (its speed)
  double move_start_s_ = 0;
  std::array<double, kCables> start_axis_mm_{};

  // Measuring after a move.
  static constexpr int kMinRestFrames = 3;  ///< fewest agreeing frames that say "at rest"
  RestMeasurement rest_;
  double rest_from_s_ = 0;  ///< frames captured from then on may count (the move had ended)
  double settle_until_s_ = 0;
  double measure_deadline_s_ = 0;
  std::uint64_t last_generation_ = 0;
  Eigen::Vector2d measure_sum_ = Eigen::Vector2d::Zero();
  double sigma_sum_ = 0;
  int measure_count_ = 0;

  // Homing and calibration jobs.
  std::optional<Homing> homing_;
  /// A goto with the camera in the loop: its target. At the end the robot is measured at rest
  /// and, when off by more than servo.homing_tolerance_mm, corrected like homing (homing_ then
  /// runs for the goto): while moving, the servo learns only the error across the path, so the
  /// part of the model error along the goto's line that changes between its start and its end
  /// would otherwise stay in the end point.
  std::optional<Eigen::Vector2d> arrival_target_mm_;
  std::vector<Eigen::Vector2d> calibration_poses_;
  std::vector<Eigen::Vector2d> verify_poses_;  ///< of the running verification, in visiting order
  /// 0: at the pose (model lengths); 1: lower cables paid out (hanging); 2: lower cables pulled
  /// (measured first on arrival, the travel having pulled them).
  int calibration_state_ = 0;
  bool calibration_returning_ = false;  ///< all poses measured, moving home before the solve
  double lower_offset_mm_ = 0;           ///< lower cables' offset from the model now (calibration)
  std::optional<double> ramp_to_mm_;     ///< the next start_move() ramps the lower cables to this
  double timed_until_s_ = 0;            ///< calibration_timing counted up to this tick
  void account_calibration_time(double now_s);
  void start_solve();
  bool raw_move_ = false;  ///< the move streaming is a start_cable_move(), not a trajectory
  MotorSteps raw_target_{};
  void use_model(RobotModel m);
  std::vector<calib::CalibrationSample> samples_;
  ControllerRequests requests_;      ///< made since the last tick(), handed out by it
  std::uint64_t last_request_id_ = 0;
  std::uint64_t awaited_id_ = 0;     ///< the solve or write the current phase waits for
  std::optional<RobotModel> written_model_;  ///< applied once its calibration file is written
  std::optional<calib::GeometryCalibration> last_calibration_;
  bool pose_synced_ = false;
  /// The fault is the board's port vanishing (LinkFault::disconnected), seen at
  /// LinkSnapshot::reopens == reopens_at_loss_: `clear` keeps `homed` if it came back unreset.
  bool board_lost_ = false;
  std::uint32_t reopens_at_loss_ = 0;
};

}  // namespace cdpr::control
