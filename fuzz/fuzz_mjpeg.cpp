// Fuzz target: any bytes as a camera's MJPEG frame through the daemon's decoder: the header, the
// whole-frame decode and the partial decode under tracking windows (decode_windows, libjpeg's
// crop and skip), with windows taken from the input's first 16 bytes and decoded into the same
// pooled buffer the whole frame went to. Each gives a frame or a one-line reason: never a crash,
// UB, a read or write outside the planes, or an exception.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/io/frame_pool.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"

namespace {

void check_reason(const std::string& m) {
  if (m.empty() || m.find('\n') != std::string::npos) __builtin_trap();
}

struct State {
  cdpr::io::MjpegDecoder decoder;
  cdpr::io::FrameBuffer frame{1920, 1080};
};

// Two windows from 16 bytes (x0, y0, x1, y1 as 16-bit values): inside, outside, empty or inverted.
std::vector<cdpr::PixelRect> windows_from(const std::uint8_t* p) {
  std::vector<cdpr::PixelRect> w(2);
  for (std::size_t i = 0; i < 2; ++i) {
    std::uint16_t v[4];
    std::memcpy(v, p + 8 * i, sizeof v);
    w[i] = {v[0] % 2100 - 50, v[1] % 1200 - 50, v[2] % 2100 - 50, v[3] % 1200 - 50};
  }
  return w;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static State s;
  if (size < 16) return 0;
  const std::vector<cdpr::PixelRect> windows = windows_from(data);
  const std::span<const std::uint8_t> jpeg(data + 16, size - 16);
  if (auto h = s.decoder.read_header(jpeg); !h) check_reason(h.error().message);
  if (auto r = s.decoder.decode(jpeg, s.frame); !r) check_reason(r.error().message);
  if (auto r = s.decoder.decode_windows(jpeg, windows, s.frame); !r) check_reason(r.error().message);
  if (auto r = s.decoder.decode_windows(jpeg, std::span(windows).first(1), s.frame); !r) check_reason(r.error().message);
  return 0;
}
