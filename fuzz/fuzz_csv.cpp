// Fuzz target: any bytes as each CSV file the project reads: calibration samples
// (`cdpr calibrate geometry`), path polylines (`cdpr ctl path`, `cdpr board run`, `cdpr report`)
// and command recordings (`cdpr report paths`). Each parser gives rows or a one-line reason
// naming the file: never a crash, UB or an exception; the rows it gives are finite numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "cdpr/calib/samples.hpp"
#include "cdpr/control/path.hpp"
#include "cdpr/io/command_client.hpp"

namespace {

void check_reason(const std::string& m) {
  if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (auto s = cdpr::calib::parse_samples_csv(text, "fuzz.csv"); !s) check_reason(s.error().message);
  if (auto p = cdpr::control::parse_polyline_csv(text, "fuzz.csv"); !p) {
    check_reason(p.error().message);
  } else {
    for (const auto& v : *p) {
      if (!std::isfinite(v.x()) || !std::isfinite(v.y())) __builtin_trap();
    }
  }
  if (auto r = cdpr::io::parse_record_csv(text, "fuzz.csv"); !r) check_reason(r.error().message);
  return 0;
}
