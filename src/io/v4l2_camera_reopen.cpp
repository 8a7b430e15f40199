// Backoff and ReopeningSource (declared in v4l2_camera.hpp): the camera-recovery policy.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cdpr/io/v4l2_camera.hpp"

namespace cdpr::io {

Backoff::Backoff(double initial_s, double factor, double max_s)
    : initial_s_(initial_s), factor_(factor < 1 ? 1 : factor), max_s_(max_s < initial_s ? initial_s : max_s) {}

double Backoff::on_failure() {
  const double d = initial_s_ * std::pow(factor_, failures_);
  ++failures_;
  return std::min(d, max_s_);
}

ReopeningSource::Clock ReopeningSource::system_clock() {
  return Clock{[] { return static_cast<double>(monotonic_now_ns()) * 1e-9; },
               [](double s) {
                 if (s <= 0) return;
                 timespec ts{static_cast<time_t>(s), static_cast<long>((s - std::floor(s)) * 1e9)};
                 nanosleep(&ts, nullptr);
               }};
}

ReopeningSource::ReopeningSource(Opener open, Backoff backoff, double frame_timeout_s, Clock clock)
    : open_(std::move(open)), backoff_(backoff), frame_timeout_s_(frame_timeout_s), clock_(std::move(clock)) {
  next_attempt_s_ = clock_.now_s();
}

Result<GrabStatus> ReopeningSource::failed(const std::string& why) {
  last_error_was_frame_ = false;
  if (source_) lost_by_closed_ += source_->frames_lost();
  source_.reset();
  last_error_ = why;
  next_attempt_s_ = clock_.now_s() + backoff_.on_failure();
  return fail(why);
}

Result<GrabStatus> ReopeningSource::grab(FrameBuffer& into, double timeout_s) {
  if (!source_) {
    const double now = clock_.now_s();
    if (now < next_attempt_s_) {
      clock_.sleep_s(std::min(timeout_s, next_attempt_s_ - now));
      return GrabStatus::timeout;
    }
    auto opened = open_();
    if (!opened) return failed(opened.error().message);
    source_ = std::move(*opened);
    if (ever_opened_) ++reopens_;
    ever_opened_ = true;
    last_frame_s_ = clock_.now_s();
  }
  auto r = source_->grab(into, timeout_s);
  const double now = clock_.now_s();
  if (!r && source_->last_error_was_frame()) {
    // One bad frame (corrupt JPEG): the camera is fine, reopening it would lose a second or
    // more. Only a camera that gives nothing but bad frames for frame_timeout_s is reopened.
    if (now - last_frame_s_ > frame_timeout_s_) return failed(r.error().message + " (no good frame for a while)");
    last_error_was_frame_ = true;
    return r;
  }
  if (!r) return failed(r.error().message);
  last_error_was_frame_ = false;
  if (*r == GrabStatus::frame) {
    last_frame_s_ = now;
    backoff_.reset();
    last_error_.clear();
  } else if (*r == GrabStatus::timeout && now - last_frame_s_ > frame_timeout_s_) {
    char msg[96];
    std::snprintf(msg, sizeof msg, "no frame for %.1f s", now - last_frame_s_);
    return failed(source_->describe() + ": " + msg);
  }
  return r;
}

std::uint64_t ReopeningSource::frames_lost() const { return lost_by_closed_ + (source_ ? source_->frames_lost() : 0); }

std::string ReopeningSource::describe() const { return source_ ? source_->describe() : "camera (closed)"; }

SourceStatus ReopeningSource::status() const {
  SourceStatus s;
  s.reopens = reopens_;
  s.watches_silence = true;
  if (source_) return s;
  if (last_error_.empty()) {
    s.state = SourceStatus::State::opening;
    return s;
  }
  s.state = SourceStatus::State::reopening;
  s.seconds = std::max(0.0, next_attempt_s_ - clock_.now_s());
  s.set_detail(last_error_);
  return s;
}

}  // namespace cdpr::io
