#include "cdpr/runtime/controller_worker.hpp"

#include <pthread.h>
#include <sched.h>

#include <cstdio>

#include "cdpr/calib/geometry_calibration.hpp"
#include "cdpr/core/atomic_file.hpp"

namespace cdpr::runtime {

namespace {

void merge(ControllerWorker::Outcome& from, control::ControllerInput& into) {
  if (from.solved) into.solved = std::move(from.solved);
  if (from.written) into.calibration_written = std::move(from.written);
  from = {};
}

void name_worker_thread() { pthread_setname_np(pthread_self(), "cdpr-worker"); }

}  // namespace

ControllerWorker::ControllerWorker(bool threaded) : threaded_(threaded) {
  if (threaded_) thread_ = std::thread([this] { run(); });
}

ControllerWorker::~ControllerWorker() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
  thread_.join();
}

ControllerWorker::Outcome ControllerWorker::carry_out(control::ControllerRequests& r) {
  Outcome out;
  if (r.solve) {
    const control::SolveRequest& s = *r.solve;
    out.solved = control::RequestOutcome<calib::GeometryCalibration>{
        s.id, calib::calibrate_geometry(s.robot, s.drives, s.calibration, s.samples)};
  }
  if (r.samples) {
    if (auto w = write_file_atomically(r.samples->path, r.samples->contents); !w) {
      std::fprintf(stderr, "cdpr-servod: calibration samples not written: %s\n", w.error().message.c_str());
    }
  }
  if (r.calibration) {
    out.written = control::RequestOutcome<void>{r.calibration->id,
                                                write_file_atomically(r.calibration->path, r.calibration->contents)};
  }
  return out;
}

void ControllerWorker::post(control::ControllerRequests&& requests) {
  if (requests.empty()) return;
  if (!threaded_) {
    Outcome o = carry_out(requests);
    if (!local_) local_.emplace();
    if (o.solved) local_->solved = std::move(o.solved);
    if (o.written) local_->written = std::move(o.written);
    return;
  }
  if (!jobs_.try_push(std::move(requests))) {
    // Sixteen jobs outstanding cannot happen (the controller waits for each); answer anyway so
    // it never waits for work that was not taken.
    if (!local_) local_.emplace();
    using control::RequestOutcome;
    if (requests.solve) local_->solved = RequestOutcome<calib::GeometryCalibration>{requests.solve->id, fail("calibration worker busy")};
    if (requests.calibration) local_->written = RequestOutcome<void>{requests.calibration->id, fail("calibration worker busy")};
    return;
  }
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
}

void ControllerWorker::collect(control::ControllerInput& in) {
  if (local_) {
    merge(*local_, in);
    local_.reset();
  }
  while (outcomes_.try_pop(popped_)) merge(popped_, in);
}

const control::ControllerStatus& tick_controller(control::Controller& ctl, ControllerWorker& worker,
                                                control::ControllerInput& in) {
  worker.collect(in);
  control::ControllerOutput out = ctl.tick(in);
  in.solved.reset();
  in.calibration_written.reset();
  worker.post(std::move(out.requests));
  return out.status;
}

void ControllerWorker::run() {
  // Created by the control thread, which may run SCHED_FIFO: a solve must never compete with
  // the real-time threads, so the worker runs under normal scheduling whatever its creator has.
  sched_param normal{};
  (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
  name_worker_thread();
  while (true) {
    const std::uint64_t seen = posted_.load(std::memory_order_acquire);
    if (control::ControllerRequests* job = jobs_.front()) {
      Outcome o = carry_out(*job);
      jobs_.pop();
      if (o.solved || o.written) {
        // The control thread takes outcomes every tick: the queue never stays full for long.
        while (!outcomes_.try_push(std::move(o))) std::this_thread::yield();
      }
      continue;
    }
    if (stop_.load()) return;
    posted_.wait(seen, std::memory_order_acquire);
  }
}

}  // namespace cdpr::runtime
