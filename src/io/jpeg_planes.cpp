#include "cdpr/io/jpeg_planes.hpp"

#include <fstream>
#include <iterator>

#include <turbojpeg.h>

#include "cdpr/io/mjpeg_decoder.hpp"

namespace cdpr::io {

namespace {

// Larger frames than this are no camera's; the limit keeps a forged header (a few bytes that
// claim 65535x65535) from asking for gigabytes of planes. 8000x6000 (48 Mpx) fits.
constexpr int kMaxSidePx = 16384;
constexpr long long kMaxPixels = 1LL << 26;  // 67 Mpx

const char* subsamp_name(int s) {
  switch (s) {
    case TJSAMP_444: return "4:4:4";
    case TJSAMP_422: return "4:2:2";
    case TJSAMP_420: return "4:2:0";
    case TJSAMP_GRAY: return "grayscale";
    case TJSAMP_440: return "4:4:0";
    case TJSAMP_411: return "4:1:1";
    default: return "unknown";
  }
}

}  // namespace

Result<JpegPlaneLayout> jpeg_plane_layout(int width, int height, int tj_subsamp) {
  if (width <= 0 || height <= 0) return fail("JPEG has zero size");
  if (width > kMaxSidePx || height > kMaxSidePx ||
      static_cast<long long>(width) * static_cast<long long>(height) > kMaxPixels) {
    return fail("JPEG " + std::to_string(width) + "x" + std::to_string(height) +
                " is too large (at most 16384 px a side and 67 Mpx)");
  }
  // The detector reads chroma at full or half resolution per axis; 4:1:1 (quarter width) and
  // subsamplings this libjpeg-turbo cannot name are refused rather than misread.
  if (tj_subsamp != TJSAMP_444 && tj_subsamp != TJSAMP_422 && tj_subsamp != TJSAMP_420 &&
      tj_subsamp != TJSAMP_440 && tj_subsamp != TJSAMP_GRAY) {
    return fail(std::string("JPEG chroma subsampling ") + subsamp_name(tj_subsamp) +
                " is not supported (4:2:0, 4:2:2, 4:4:0, 4:4:4 only)");
  }
  JpegPlaneLayout l;
  l.width = width;
  l.height = height;
  l.gray = tj_subsamp == TJSAMP_GRAY;
  // turbojpeg's own plane sizes are what tjDecompressToYUVPlanes writes; never w x h.
  l.padded_width = tjPlaneWidth(0, width, tj_subsamp);
  l.padded_height = tjPlaneHeight(0, height, tj_subsamp);
  if (!l.gray) {
    l.chroma_width = l.padded_chroma_width = tjPlaneWidth(1, width, tj_subsamp);
    l.chroma_height = l.padded_chroma_height = tjPlaneHeight(1, height, tj_subsamp);
  }
  if (l.padded_width < width || l.padded_height < height) return fail("JPEG plane size overflow");
  return l;
}

YCbCrView JpegPlanes::view() const {
  YCbCrView v;
  v.y = {y.data(), width, height, y_stride};
  v.cb = {cb.data(), chroma_width, chroma_height, chroma_stride};
  v.cr = {cr.data(), chroma_width, chroma_height, chroma_stride};
  return v;
}

Result<JpegPlanes> decode_jpeg_planes(std::span<const std::uint8_t> bytes) {
  MjpegDecoder decoder;
  auto layout = decoder.read_header(bytes);
  if (!layout) return std::unexpected(layout.error());
  const JpegPlaneLayout& l = *layout;
  if (l.gray) return fail("grayscale JPEG (the landmarks are found by colour)");
  JpegPlanes p;
  p.width = l.width;
  p.height = l.height;
  p.chroma_width = l.chroma_width;
  p.chroma_height = l.chroma_height;
  p.y_stride = l.padded_width;
  p.chroma_stride = l.padded_chroma_width;
  p.y.resize(static_cast<std::size_t>(l.padded_width) * static_cast<std::size_t>(l.padded_height));
  p.cb.resize(static_cast<std::size_t>(l.padded_chroma_width) * static_cast<std::size_t>(l.padded_chroma_height));
  p.cr.resize(p.cb.size());
  auto done = decoder.decode_into(bytes, l, PlaneTargets{p.y.data(), p.cb.data(), p.cr.data(), p.y_stride, p.chroma_stride});
  if (!done) return std::unexpected(done.error());
  return p;
}

Result<JpegPlanes> read_jpeg_planes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(path + ": cannot open");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto r = decode_jpeg_planes(bytes);
  if (!r) return fail(path + ": " + r.error().message);
  return r;
}

}  // namespace cdpr::io
