#include "cdpr/runtime/scan_sequencer.hpp"

#include <cmath>
#include <cstdio>

namespace cdpr::runtime {

namespace {

constexpr double kMeasureTimeoutS = 10.0;   // at a section, for scan.offset_frames camera measurements
constexpr double kRotaryTimeoutS = 120.0;   // for the rotary axis to reach a view's angle
constexpr double kRotaryToleranceDeg = 0.02;  // reported vs commanded angle (a few board steps)
constexpr int kGotoTries = 3;  // gotos per section that may end off their target

}  // namespace

ScanSequencer::ScanSequencer(const ScanConfig& cfg, ScanWorker* worker) : cfg_(cfg), worker_(worker) {
  goto_.kind = control::CommandKind::go_to;
  goto_.args.reserve(3);
}

control::CommandAck ScanSequencer::start(const control::ControllerCommand& cmd, const control::Controller& ctl, double) {
  control::CommandAck a{cmd.id, false, {}};
  const control::Mode mode = ctl.status().mode;
  if (!worker_) {
    a.reason = "scan refused: no head camera (scan.capture) in this daemon";
  } else if (active()) {
    a.reason = "scan refused: a scan is running; send stop first";
  } else if (mode == control::Mode::fault) {
    a.reason = "scan refused: in fault (" + ctl.status().fault_reason + "): send clear first";
  } else if (mode != control::Mode::idle && mode != control::Mode::holding) {
    a.reason = std::string("scan refused: busy: ") + to_string(mode) + "; send stop first";
  } else if (!cmd.points_error.empty()) {
    a.reason = "scan refused: " + cmd.points_error;
  } else if (cmd.points.empty()) {
    a.reason = "scan refused: the plan has no rows";
  }
  if (!a.reason.empty()) return a;
  id_ = cmd.id;
  ++job_;
  rows_ = cmd.points;
  speed_mm_s_ = cmd.args.empty() ? cfg_.speed_mm_s : cmd.args[0];
  section_errors_.clear();
  section_errors_.reserve(rows_.size());
  row_ = 0;
  grab_ = ScanRequest{};
  grab_.kind = ScanRequest::Kind::begin;
  grab_.job = job_;
  grab_.text = cmd.text;
  posted_ = false;
  stop_requested_ = false;
  fail_reason_.clear();
  progress_due_ = false;
  phase_ = Phase::beginning;
  a.accepted = true;
  return a;
}

void ScanSequencer::fail(std::string reason) {
  fail_reason_ = std::move(reason);
  phase_ = Phase::aborting;
  grab_.kind = ScanRequest::Kind::abort;
  grab_.text.clear();
  posted_ = false;
}

void ScanSequencer::ack(SpscQueue<AckSample>& acks, bool done, bool ok, std::string reason) {
  AckSample a;
  a.id = id_;
  a.name = "scan";
  a.accepted = true;
  a.done = done;
  a.succeeded = ok;
  a.reason = std::move(reason);
  if (done) a.error_mm = section_errors_;
  (void)acks.try_push(std::move(a));
}

bool ScanSequencer::collect(ScanOutcome& o) {
  while (worker_->collect(o)) {
    if (o.job == job_ && o.kind == grab_.kind) return true;  // else an abandoned job's outcome
  }
  return false;
}

void ScanSequencer::next_row(control::Controller& ctl, double now_s) {
  if (row_ >= rows_.size()) {
    phase_ = Phase::committing;
    grab_.kind = ScanRequest::Kind::commit;
    posted_ = false;
    return;
  }
  const double offset = rows_[row_].x();
  if (row_ > 0 && offset == section_offset_) {
    phase_ = Phase::turning;
    posted_ = false;
    return;
  }
  section_offset_ = offset;
  goto_tries_ = 1;
  submit_goto(ctl, now_s);
}

void ScanSequencer::submit_goto(control::Controller& ctl, double now_s) {
  const Eigen::Vector2d target = cfg_.pose_for(section_offset_);
  goto_.id = next_goto_id_--;
  goto_.args.clear();
  goto_.args.push_back(target.x());
  goto_.args.push_back(target.y());
  goto_.args.push_back(speed_mm_s_);
  const control::CommandAck a = ctl.submit(goto_, now_s);
  if (!a.accepted) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "section at %g mm: ", section_offset_);
    fail(buf + a.reason);
    return;
  }
  phase_ = Phase::to_section;
}

void ScanSequencer::step(control::Controller& ctl, control::MotionLink& link, const control::EffectorMeasurement& latest,
                         double now_s, SpscQueue<AckSample>& acks) {
  if (phase_ == Phase::idle) return;
  if (progress_due_) {
    char buf[16];  // "view 9999/9999" fits the string's own buffer: no allocation
    std::snprintf(buf, sizeof buf, "view %zu/%zu", row_, rows_.size());
    ack(acks, false, false, buf);
    progress_due_ = false;
  }
  const control::ControllerStatus& st = ctl.status();
  if (phase_ != Phase::aborting && phase_ != Phase::committing) {
    if (stop_requested_) {
      if (phase_ == Phase::turning) link.stop();
      fail("stopped");
    } else if (st.mode == control::Mode::fault) {
      fail("fault: " + st.fault_reason);
    }
  }
  stop_requested_ = false;
  const control::LinkSnapshot& snap = link.snapshot();
  switch (phase_) {
    case Phase::beginning:
    case Phase::grabbing:
    case Phase::committing:
    case Phase::aborting:
      worker_step(ctl, now_s, acks);
      break;
    case Phase::to_section:
      if (st.finished_id == goto_.id) {
        if (!st.finished_ok) {
          char buf[96];
          std::snprintf(buf, sizeof buf, "section at %g mm: goto ", section_offset_);
          fail(buf + st.finished_reason);
          break;
        }
        if (!st.finished_reason.empty() && goto_tries_ < kGotoTries) {
          // Ended off its target after the goto's own corrections (a loaded machine, a bump):
          // once more from where it is; after that the section stays where the camera measures it.
          ++goto_tries_;
          submit_goto(ctl, now_s);
          break;
        }
        phase_ = Phase::measuring;
        pose_sum_.setZero();
        pose_sq_.setZero();
        pose_n_ = 0;
        last_generation_ = latest.generation;
        settle_until_s_ = now_s;  // frames captured from now on are at rest
        deadline_s_ = now_s + kMeasureTimeoutS;
      }
      break;
    case Phase::measuring:
      measure(latest, now_s);
      break;
    case Phase::turning:
      turn(link, snap, now_s);
      break;
    case Phase::settling:
      if (now_s >= settle_until_s_) {
        phase_ = Phase::grabbing;
        grab_.kind = ScanRequest::Kind::grab;
        grab_.index = static_cast<int>(row_);
        grab_.angle_deg = rows_[row_].y();
        grab_.reported_angle_deg = snap.reported_rotary_deg;
        posted_ = false;
      }
      break;
    case Phase::idle:
      break;
  }
}

void ScanSequencer::worker_step(control::Controller& ctl, double now_s, SpscQueue<AckSample>& acks) {
  ScanOutcome o;
  if (!posted_) posted_ = worker_->post(grab_);
  if (!posted_ || !collect(o)) return;
  if (phase_ == Phase::aborting) {
    phase_ = Phase::idle;
    ack(acks, true, false, fail_reason_);
  } else if (!o.ok) {
    fail(o.error);
  } else if (phase_ == Phase::committing) {
    phase_ = Phase::idle;
    ack(acks, true, true, "");
  } else {
    if (phase_ == Phase::grabbing) {
      ++row_;
      progress_due_ = true;
    }
    next_row(ctl, now_s);
  }
}

void ScanSequencer::measure(const control::EffectorMeasurement& m, double now_s) {
  if (m.generation != last_generation_) {
    last_generation_ = m.generation;
    if (m.found && m.frame_time_s >= settle_until_s_) {
      pose_sum_ += m.pose_mm;
      pose_sq_ += m.pose_mm.cwiseProduct(m.pose_mm);
      ++pose_n_;
    }
  }
  if (pose_n_ >= cfg_.offset_frames) {
    const double n = pose_n_;
    const Eigen::Vector2d mean = pose_sum_ / n;
    const Eigen::Vector2d var = (pose_sq_ / n - mean.cwiseProduct(mean)).cwiseMax(0.0);
    const Eigen::Vector2d d = cfg_.axis_direction;
    grab_.nominal_offset_mm = section_offset_;
    grab_.measured_offset_mm = cfg_.offset_at(mean);
    grab_.lateral_mm = cfg_.lateral_at(mean);
    grab_.shift_x_mm = -grab_.lateral_mm * cfg_.lateral_in_plane.x();
    grab_.shift_y_mm = -grab_.lateral_mm * cfg_.lateral_in_plane.y();
    grab_.offset_sigma_mm = std::sqrt((d.x() * d.x() * var.x() + d.y() * d.y() * var.y()) / std::max(1.0, n - 1));
    grab_.offset_frames = pose_n_;
    section_errors_.push_back(grab_.measured_offset_mm - section_offset_);
    phase_ = Phase::turning;
    posted_ = false;
  } else if (now_s > deadline_s_) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "section at %g mm: %d of %d camera measurements of the effector at rest in %g s",
                  section_offset_, pose_n_, cfg_.offset_frames, kMeasureTimeoutS);
    fail(buf);
  }
}

void ScanSequencer::turn(control::MotionLink& link, const control::LinkSnapshot& snap, double now_s) {
  const double angle = rows_[row_].y();
  if (!posted_) {
    if (auto r = link.queue_rotary_move(angle, cfg_.rotary_feed_deg_min); !r) {
      fail("rotary axis: " + r.error().message);
      return;
    }
    posted_ = true;
    deadline_s_ = now_s + kRotaryTimeoutS;
    return;
  }
  if (snap.rotary_valid && std::abs(snap.reported_rotary_deg - angle) <= kRotaryToleranceDeg && !snap.board_moving &&
      link.drained()) {
    phase_ = Phase::settling;
    settle_until_s_ = now_s + cfg_.settle_s;
  } else if (now_s > deadline_s_) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "rotary axis %c did not reach %g deg in %g s (reported %s%g)", cfg_.rotary_axis, angle,
                  kRotaryTimeoutS, snap.rotary_valid ? "" : "nothing, last ", snap.reported_rotary_deg);
    fail(buf);
  }
}

}  // namespace cdpr::runtime
