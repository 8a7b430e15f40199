// The user's side of the daemon's command protocol (issue 6), used by `cdpr ctl`, the demo and
// the integration test: send a command_t on CDPR_COMMAND with a fresh id, match the
// command_ack_t replies on CDPR_COMMAND_ACK by that id, retransmit (same id) until the first
// acknowledgement, optionally wait for completion, and record the camera's measurements
// (CDPR_LANDMARKS) with the planned pose (CDPR_STATE) while the command runs.
//
// Protocol (the daemon implements it): the first ack is {accepted, done = false}, or a refusal
// {accepted = false, done = true, reason}; an accepted command gets a second ack {done = true,
// succeeded, reason, error_mm} when it ends (both may come back to back). A repeated id is the
// same command: the daemon must not execute it twice, only acknowledge it again.
//
// Received messages are untrusted: malformed ones are counted and ignored.
// Times are seconds of the client's monotonic clock (injectable, for tests); positions mm.
// Threads: a CommandClient and its Bus belong to one thread; handlers run inside send()/listen().
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <cdpr/health_t.hpp>
#include <cdpr/state_t.hpp>

#include "cdpr/core/clock.hpp"
#include "cdpr/core/result.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/io/lcm_channels.hpp"

namespace cdpr::io {

/// A fresh command id, > 0, unique per process and call: (pid << 32) ^ monotonic ns, bumped
/// when a call would repeat the previous id. Any thread.
std::int64_t new_command_id();

/// Seconds on a monotonic clock.
using Clock = std::function<double()>;

struct CommandRequest {
  std::string name;          ///< home, goto, line, circle, square, path, stop, estop, clear, calibrate
  std::vector<double> args;  ///< as control/controller.hpp parse_command() takes them
  std::string text;          ///< path: the CSV file (absolute: the daemon has its own cwd)
};

struct CommandWaitOptions {
  double ack_timeout_s = 3.0;     ///< for the first acknowledgement, from the first transmission
  double retransmit_s = 0.3;      ///< resend (same id) while no acknowledgement has come
  bool wait_done = false;         ///< also wait for the done ack
  double done_timeout_s = 600.0;  ///< for the done ack, from the accept ack
  /// While waiting for the done ack: the daemon is gone when no CDPR_STATE came for this long
  /// (it publishes every control step), or restarted when the state's instance id changed.
  double daemon_silence_s = 2.0;
  /// Set by another thread or a signal handler: stop waiting (outcome interrupted).
  const std::atomic<bool>* cancel = nullptr;
};

enum class CommandOutcome {
  accepted,       ///< accepted; completion not waited for (or not reported yet)
  succeeded,      ///< done ack: finished as asked
  refused,        ///< first ack refused it
  failed,         ///< done ack: did not finish as asked
  no_ack,         ///< no acknowledgement within ack_timeout_s
  no_completion,  ///< accepted, but no done ack within done_timeout_s
  daemon_lost,    ///< accepted, then the daemon stopped publishing or restarted
  interrupted,    ///< the wait was cancelled (CommandWaitOptions::cancel)
};
const char* to_string(CommandOutcome o);
/// `cdpr ctl`'s exit status: 0 accepted / succeeded, 1 refused / failed / interrupted, 3 timed
/// out or the daemon lost.
int exit_status(CommandOutcome o);

/// What the last acknowledgement said (or, on a timeout, what was known).
struct CommandReply {
  std::int64_t id = 0;
  std::string name;
  CommandOutcome outcome = CommandOutcome::no_ack;
  bool accepted = false;
  bool done = false;
  bool succeeded = false;
  std::string reason;             ///< refusal / failure reason, or what timed out
  std::vector<double> error_mm;   ///< from the done ack
  /// The daemon that acknowledged (its instance id, random per start; 0: no acknowledgement),
  /// so a user can tell which daemon on the LCM URL answered.
  std::int64_t instance_id = 0;
  double elapsed_s = 0;           ///< first transmission -> last ack (or the timeout)
  int transmissions = 0;          ///< how often the command went out (retransmissions + 1)
};

/// One row of a `--record` CSV: a CDPR_LANDMARKS effector measurement between the accept and
/// the done ack, with the latest CDPR_STATE planned pose. t_s is the receive time after the
/// accept ack; frame_t_s the frame's capture time on the same axis (t_s minus the frame's age
/// when published, utime - frame_utime, so the two hosts' clocks need not agree).
struct RecordRow {
  double t_s = 0;
  double frame_t_s = 0;
  bool measured_valid = false;
  double x_mm = 0, y_mm = 0;              ///< meaningful when measured_valid
  double sigma_x_mm = 0, sigma_y_mm = 0;  ///< meaningful when measured_valid
  bool planned_valid = false;             ///< false: no CDPR_STATE heard yet
  double planned_x_mm = 0, planned_y_mm = 0;
  /// Simulator only: where the robot really was when the frame was taken (CDPR_SIM_TRUTH at the
  /// frame's capture time, interpolated); false on a real robot.
  bool true_valid = false;
  double true_x_mm = 0, true_y_mm = 0;
  /// The frame's capture time on the daemon's clock (landmarks_t.frame_utime); not in the CSV.
  std::int64_t frame_utime = 0;
};

/// `t_s,frame_t_s,measured_valid,x_mm,y_mm,sigma_x_mm,sigma_y_mm,planned_x_mm,planned_y_mm,true_x_mm,true_y_mm`
/// (no newline). Fields that are not valid are empty. The parser also reads files without the
/// two true_ columns (recorded before they existed).
const char* record_csv_header();
std::string format_record_csv(std::span<const RecordRow> rows);
/// Writes the CSV (header + rows) to `file`; the error names the file.
Result<void> write_record_csv(const std::string& file, std::span<const RecordRow> rows);
/// Parses a recorded CSV; errors are one line naming `name`, the 1-based line and the column.
Result<std::vector<RecordRow>> parse_record_csv(const std::string& text, const std::string& name);
Result<std::vector<RecordRow>> read_record_csv(const std::string& file);

/// The latest telemetry heard (cdpr ctl status).
struct Telemetry {
  std::optional<cdpr::state_t> state;
  std::optional<cdpr::health_t> health;
  double state_age_s = 0;   ///< now minus when the state was received
  double health_age_s = 0;
};

class CommandClient {
 public:
  /// Subscribes to the ack, state, landmarks and health channels on `bus` (before anything is
  /// sent, so no reply can be missed). `bus` must outlive the client.
  static Result<std::unique_ptr<CommandClient>> create(Bus& bus, Clock clock = monotonic_now_s);
  ~CommandClient();
  CommandClient(const CommandClient&) = delete;
  CommandClient& operator=(const CommandClient&) = delete;

  /// Sends `req` with id `id` (new_command_id() when 0) and waits as `opt` says. The request is
  /// not validated here (cdpr ctl runs parse_command first). `record`: rows are appended for
  /// every CDPR_LANDMARKS message received between the accept ack and the done ack. An error
  /// only when the bus fails; refusals and timeouts are outcomes.
  Result<CommandReply> send(const CommandRequest& req, const CommandWaitOptions& opt, std::int64_t id = 0,
                            std::vector<RecordRow>* record = nullptr);

  /// Listens until both a state and a health message were heard or timeout_s passed.
  Result<Telemetry> listen(double timeout_s);

  /// Received messages that did not decode (ignored).
  std::int64_t malformed_messages() const;

 private:
  struct Shared;
  CommandClient(Bus& bus, Clock clock, std::shared_ptr<Shared> shared);
  Bus& bus_;
  Clock clock_;
  std::shared_ptr<Shared> shared_;  // shared with the bus handlers, which the Bus cannot drop
  std::vector<std::uint8_t> scratch_;
};

}  // namespace cdpr::io
