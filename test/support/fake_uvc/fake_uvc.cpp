// FakeUvc: installs the emulated device for the interposed system calls (fake_uvc.hpp).
#include "fake_uvc.hpp"

#include <stdexcept>

#include "fake_uvc_device.hpp"

namespace cdpr::test::fake_uvc {

FakeUvc::FakeUvc(Config config) : device_(std::make_shared<Device>(std::move(config))) {
  if (installed_device()) throw std::logic_error("fake_uvc: one emulated camera at a time");
  install_device(device_);
}

FakeUvc::~FakeUvc() { install_device(nullptr); }

void FakeUvc::cue(const Cue& c) { device_->cue(c); }
void FakeUvc::unplug() { device_->set_present(false); }
void FakeUvc::replug() { device_->set_present(true); }
std::int64_t FakeUvc::now_ns() const { return device_->now_ns(); }
void FakeUvc::advance_ns(std::int64_t ns) { device_->advance_ns(ns); }
Stats FakeUvc::stats() const { return device_->stats(); }
std::int32_t FakeUvc::control(std::uint32_t id) const { return device_->control(id); }
Mode FakeUvc::current_mode() const { return device_->current_mode(); }
std::uint32_t FakeUvc::bytes_per_line() const { return device_->bytes_per_line(); }

}  // namespace cdpr::test::fake_uvc
