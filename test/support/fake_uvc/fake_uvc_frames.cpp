// Frame payloads for the emulated camera: DHT stripping (what a C920's MJPEG looks like),
// JPEG -> packed YUYV (limited range BT.601, the camera's YUYV), and JPEG frame lists.
// Pure except jpeg_files (reads files). Threads: any (a callback's cache is not shared).
#include <linux/videodev2.h>
#include <turbojpeg.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <stdexcept>

#include "fake_uvc.hpp"

namespace cdpr::test::fake_uvc {

namespace {
// Calls f(marker, segment start, segment size incl. marker) for each header segment; returns
// the offset of the entropy-coded data after SOS (or the size if there is none).
template <class F>
std::size_t for_each_segment(std::span<const std::uint8_t> j, F f) {
  std::size_t i = 2;  // after SOI
  while (i + 4 <= j.size() && j[i] == 0xFF) {
    const std::uint8_t marker = j[i + 1];
    const std::size_t len = static_cast<std::size_t>(j[i + 2]) << 8 | j[i + 3];
    f(marker, i, len + 2);
    i += len + 2;
    if (marker == 0xDA) return i;  // SOS: the scan follows
  }
  return j.size();
}

std::uint8_t clamp_byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }
}  // namespace

bool has_dht(std::span<const std::uint8_t> jpeg) {
  bool found = false;
  for_each_segment(jpeg, [&](std::uint8_t m, std::size_t, std::size_t) { found = found || m == 0xC4; });
  return found;
}

std::vector<std::uint8_t> strip_dht(std::span<const std::uint8_t> jpeg) {
  if (jpeg.size() < 4) return {jpeg.begin(), jpeg.end()};
  std::vector<std::uint8_t> out(jpeg.begin(), jpeg.begin() + 2);
  const std::size_t scan = for_each_segment(jpeg, [&](std::uint8_t m, std::size_t at, std::size_t n) {
    if (m != 0xC4) out.insert(out.end(), jpeg.begin() + static_cast<std::ptrdiff_t>(at), jpeg.begin() + static_cast<std::ptrdiff_t>(std::min(at + n, jpeg.size())));
  });
  if (scan < jpeg.size()) out.insert(out.end(), jpeg.begin() + static_cast<std::ptrdiff_t>(scan), jpeg.end());
  return out;
}

std::vector<std::uint8_t> jpeg_to_yuyv(std::span<const std::uint8_t> jpeg, std::uint32_t bytes_per_line) {
  tjhandle h = tjInitDecompress();
  int w = 0, ht = 0, sub = 0, cs = 0;
  std::vector<std::uint8_t> rgb;
  if (tjDecompressHeader3(h, jpeg.data(), jpeg.size(), &w, &ht, &sub, &cs) == 0) {
    rgb.resize(static_cast<std::size_t>(w) * ht * 3);
    if (tjDecompress2(h, jpeg.data(), jpeg.size(), rgb.data(), w, w * 3, ht, TJPF_RGB, TJFLAG_ACCURATEDCT) != 0) rgb.clear();
  }
  tjDestroy(h);
  if (rgb.empty()) throw std::runtime_error("fake_uvc: not a decodable JPEG");
  // Padding bytes get a value no real pixel row would show, so reading them is visible.
  std::vector<std::uint8_t> out(static_cast<std::size_t>(bytes_per_line) * ht, 0xEE);
  for (int y = 0; y < ht; ++y) {
    for (int x = 0; x + 1 < w; x += 2) {
      double yy[2], cb = 0, cr = 0;
      for (int k = 0; k < 2; ++k) {
        const std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * w + x + k) * 3];
        yy[k] = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
        cb += (-0.168736 * p[0] - 0.331264 * p[1] + 0.5 * p[2]) / 2;
        cr += (0.5 * p[0] - 0.418688 * p[1] - 0.081312 * p[2]) / 2;
      }
      std::uint8_t* o = &out[static_cast<std::size_t>(y) * bytes_per_line + static_cast<std::size_t>(x) * 2];
      // Studio swing: Y 16-235, C 16-240 around 128 (V4L2's default quantization for YUV).
      o[0] = clamp_byte(16 + yy[0] * 219.0 / 255.0);
      o[1] = clamp_byte(128 + cb * 224.0 / 255.0);
      o[2] = clamp_byte(16 + yy[1] * 219.0 / 255.0);
      o[3] = clamp_byte(128 + cr * 224.0 / 255.0);
    }
  }
  return out;
}

FrameCallback jpeg_frames(std::vector<std::vector<std::uint8_t>> jpegs) {
  if (jpegs.empty()) throw std::invalid_argument("fake_uvc: no frames");
  struct State {
    std::vector<std::vector<std::uint8_t>> jpegs;
    std::map<std::pair<std::size_t, std::uint32_t>, std::vector<std::uint8_t>> yuyv;  // (image, pitch)
  };
  auto s = std::make_shared<State>();
  s->jpegs = std::move(jpegs);
  return [s](const FrameRequest& r, std::span<std::uint8_t> out) -> std::size_t {
    const std::size_t i = r.sequence % s->jpegs.size();
    const std::vector<std::uint8_t>* src = &s->jpegs[i];
    if (r.fourcc == V4L2_PIX_FMT_YUYV) {
      auto& cached = s->yuyv[{i, r.bytes_per_line}];
      if (cached.empty()) cached = jpeg_to_yuyv(*src, r.bytes_per_line);
      src = &cached;
    }
    const std::size_t n = std::min(out.size(), src->size());
    std::memcpy(out.data(), src->data(), n);
    return n;
  };
}

FrameCallback jpeg_files(const std::vector<std::string>& paths) {
  std::vector<std::vector<std::uint8_t>> jpegs;
  for (const std::string& p : paths) {
    std::ifstream in(p, std::ios::binary);
    if (!in) throw std::runtime_error("fake_uvc: cannot read " + p);
    jpegs.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return jpeg_frames(std::move(jpegs));
}

}  // namespace cdpr::test::fake_uvc
