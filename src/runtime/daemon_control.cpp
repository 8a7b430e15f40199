// The control and link threads of the daemon (daemon_impl.hpp).
#include <pthread.h>
#include <sched.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

#include "cdpr/control/fixed_rate_loop.hpp"
#include "cdpr/io/grbl_link.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

constexpr double kStateRate_hz = 100.0;

bool moving_mode(Mode m) { return m == Mode::moving || m == Mode::homing || m == Mode::calibrating; }

void raise_priority(int priority) {
  if (priority <= 0) return;
  sched_param p{};
  p.sched_priority = priority;
  if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); e != 0) {
    std::fprintf(stderr, "cdpr-servod: warning: SCHED_FIFO %d for the control thread refused (%s); normal scheduling\n",
                 priority, std::strerror(e));
  }
}

AckSample make_ack(const ControllerCommand& c, bool accepted, bool done, bool ok, std::string reason) {
  AckSample a;
  a.id = c.id;
  a.name = to_string(c.kind);
  a.accepted = accepted;
  a.done = done;
  a.succeeded = ok;
  a.reason = std::move(reason);
  return a;
}

CalibrationSample calibration_sample(const Controller& ctl, std::string source, bool applied, std::string reason) {
  CalibrationSample s;
  s.source = std::move(source);
  s.applied = applied;
  s.reason = std::move(reason);
  s.robot = ctl.model().robot();
  s.drives = ctl.model().drives();
  for (int i = 0; i < 4; ++i) s.length_at_zero_steps_mm[static_cast<std::size_t>(i)] = ctl.model().length_at_zero_steps_mm()[i];
  if (const auto& cal = ctl.last_calibration(); cal && s.source == "calibrated") {
    if (!applied) {
      s.robot = cal->robot;
      s.drives = cal->drives;
      if (cal->drives.length_at_zero_steps_mm) s.length_at_zero_steps_mm = *cal->drives.length_at_zero_steps_mm;
    }
    s.sigma = cal->sigma;
    s.residual_rms_mm = cal->rms_mm;
    s.samples_used = cal->samples;
    s.samples_rejected = static_cast<int>(cal->rejected_rows.size());
  }
  return s;
}

}  // namespace

// control thread
void Daemon::Impl::run_control() {
  raise_priority(options.realtime_priority);
  LinkProxy proxy(link_channel, cfg.board.response_timeout_s + 1.0);
  // The controller starts from the board's reported position: wait for the link's first report.
  for (int i = 0; i < 2000 && !proxy.snapshot().position_valid && !stop_control.load(); ++i) {
    proxy.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const std::string cal_out = options.state_dir.empty() ? "" : options.state_dir + "/calibration.yaml";
  const std::string samples_out = options.state_dir.empty() ? "" : options.state_dir + "/calibration_samples.csv";
  Controller ctl(cfg, *model, proxy, cal_out, samples_out);
  (void)calibrations.try_push(calibration_sample(
      ctl, cfg.calibration_file.empty() ? std::string("nominal") : "file:" + cfg.calibration_file, true, ""));

  FixedRateLoop loop(cfg.control.loop_rate_hz);
  const auto state_every = static_cast<std::uint64_t>(std::max(1.0, std::round(cfg.control.loop_rate_hz / kStateRate_hz)));
  std::uint64_t tick = 0;
  std::uint64_t latency_generation = 0;
  std::int64_t reported_finished = 0;
  std::uint64_t calibration_generation = 0;
  CommandKind active_kind = CommandKind::stop;
  bool stop_sent = false;
  std::int64_t shutdown_deadline_ns = 0;
  ControllerCommand cmd;

  while (!stop_control.load(std::memory_order_relaxed)) {
    loop.wait_next();
    const std::int64_t t0 = io::monotonic_now_ns();
    const double now_s = static_cast<double>(t0) * 1e-9;
    if (options.stall_control_after_s > 0 && static_cast<double>(t0 - start_ns) * 1e-9 > options.stall_control_after_s) {
      // Test hook: a stalled control loop (no ticks, no heartbeat) until shutdown.
      if (shutdown_requested.load()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }

    while (commands.try_pop(cmd)) {
      const CommandAck a = ctl.submit(cmd, now_s);
      const bool immediate = cmd.kind == CommandKind::stop || cmd.kind == CommandKind::estop || cmd.kind == CommandKind::clear;
      if (!a.accepted) {
        (void)acks.try_push(make_ack(cmd, false, true, false, a.reason));
        continue;
      }
      (void)acks.try_push(make_ack(cmd, true, false, false, ""));
      if (immediate) {
        (void)acks.try_push(make_ack(cmd, true, true, true, ""));
      } else {
        active_kind = cmd.kind;
      }
    }

    const auto snap = measurement.read();
    ctl.tick(now_s, *snap.value);
    const ControllerStatus& st = ctl.status();
    mode.store(static_cast<int>(st.mode), std::memory_order_relaxed);

    if (st.finished_id != 0 && st.finished_id != reported_finished) {
      reported_finished = st.finished_id;
      AckSample a;
      a.id = st.finished_id;
      a.name = to_string(active_kind);
      a.accepted = true;
      a.done = true;
      a.succeeded = st.finished_ok;
      a.reason = st.finished_reason;
      if (active_kind == CommandKind::home) {
        for (int i = 0; i < st.homing.iterations; ++i) a.error_mm.push_back(st.homing.error_mm[static_cast<std::size_t>(i)]);
      }
      (void)acks.try_push(std::move(a));
      if (active_kind == CommandKind::calibrate) {
        const bool applied = st.calibration_generation != calibration_generation;
        (void)calibrations.try_push(calibration_sample(ctl, "calibrated", applied, applied ? "" : st.finished_reason));
      }
    }
    calibration_generation = st.calibration_generation;

    if (tick++ % state_every == 0) {
      StateSample s;
      s.utime = t0 / 1000;
      s.sequence = static_cast<std::int64_t>(tick);
      s.mode = st.mode;
      copy_text(s.fault, st.fault_reason);
      s.active_id = st.active_id;
      s.homed = st.homed;
      s.calibration_generation = st.calibration_generation;
      s.commanded_mm = st.commanded_mm;
      s.planned_mm = st.planned_mm;
      s.measured_mm = st.measured_mm;
      s.measured_valid = st.measured_valid;
      s.measured_sigma_mm = st.measured_sigma_mm;
      s.measurement_age_s = st.measurement_age_s;
      s.correction_mm = st.correction_mm;
      const CableLengths lengths = ctl.model().lengths_mm(st.commanded_mm);
      const LinkSnapshot& link_snap = proxy.snapshot();
      const MotorSteps reported = ctl.model().steps_for_axis_mm(link_snap.reported_axis_mm);
      for (std::size_t i = 0; i < 4; ++i) {
        s.cable_length_mm[i] = lengths[static_cast<int>(i)];
        s.target_steps[i] = st.commanded_steps[i];
        s.reported_steps[i] = reported[i];
      }
      s.reported_valid = link_snap.position_valid;
      s.loop_time_s = static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9;
      if (st.measurement_generation != latency_generation && st.measured_valid) {
        // The frame this state used for the first time: its age now is the frame-to-state latency.
        latency_generation = st.measurement_generation;
        latency_stats.record(st.measurement_age_s);
      }
      if (!states.try_push(s)) states_dropped.fetch_add(1, std::memory_order_relaxed);
    }

    if (shutdown_requested.load(std::memory_order_relaxed)) {
      if (!stop_sent) {
        stop_sent = true;
        shutdown_deadline_ns = t0 + static_cast<std::int64_t>(8e9);
        ControllerCommand stop;
        stop.kind = CommandKind::stop;
        (void)ctl.submit(stop, now_s);
      }
      const LinkSnapshot& ls = proxy.snapshot();
      const bool at_rest = !moving_mode(st.mode) && !ls.stop_in_progress && !ls.board_moving &&
                           (proxy.drained() || ls.fault != LinkFault::none);
      if (at_rest || t0 > shutdown_deadline_ns) break;
    }
    heartbeat.fetch_add(1, std::memory_order_relaxed);
    control_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9);
  }
  control_done.store(true);
}

// link thread
void Daemon::Impl::run_link() {
  LinkService service(link_channel, *link);
  FixedRateLoop loop(1000.0);
  LinkState last_state = LinkState::disconnected;
  LinkFault last_fault = LinkFault::protocol;
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    loop.wait_next();
    const std::int64_t t0 = io::monotonic_now_ns();
    service.service_once();
    const LinkSnapshot& s = link->snapshot();
    if (s.state != last_state || s.fault != last_fault) {
      last_state = s.state;
      last_fault = s.fault;
      std::string text = s.fault != LinkFault::none ? "fault: " : "";
      text.append(s.fault != LinkFault::none ? s.fault_reason : std::string(to_string(s.state)));
      link_status.set(std::move(text));
    }
    link_stats.record(static_cast<double>(io::monotonic_now_ns() - t0) * 1e-9);
  }
}

}  // namespace cdpr::runtime
