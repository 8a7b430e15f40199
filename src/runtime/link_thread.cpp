// The link thread of the daemon (daemon_impl.hpp): the real MotionLink (GrblLink) behind the
// LinkService at 1 kHz, its state and fault as the link status text.
#include "cdpr/io/grbl_link.hpp"
#include "cdpr/runtime/fixed_rate_loop.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

using control::LinkFault;
using control::LinkSnapshot;
using control::LinkState;
using control::MotionLink;

// link thread
void Daemon::Impl::run_link() {
  name_this_thread("cdpr-link");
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
      // Rare (a state change): the text, and the mutex it is shared under, are fine here.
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
