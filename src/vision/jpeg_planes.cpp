#include "cdpr/vision/jpeg_planes.hpp"

#include <fstream>
#include <iterator>
#include <memory>

#include <turbojpeg.h>

namespace cdpr::vision {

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
  if (bytes.size() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8) return fail("not a JPEG (no SOI marker)");
  if (bytes.size() > 0x7fffffffu) return fail("JPEG larger than 2 GB");
  std::unique_ptr<void, int (*)(tjhandle)> tj(tjInitDecompress(), tjDestroy);
  if (!tj) return fail("cannot initialise the JPEG decoder");
  int w = 0, h = 0, subsamp = 0, colorspace = 0;
  auto* src = const_cast<unsigned char*>(bytes.data());  // turbojpeg's API is not const-correct
  const auto len = static_cast<unsigned long>(bytes.size());
  if (tjDecompressHeader3(tj.get(), src, len, &w, &h, &subsamp, &colorspace) != 0) {
    return fail(std::string("corrupt JPEG header: ") + tjGetErrorStr2(tj.get()));
  }
  // libjpeg-turbo 2.1 can accept a header cut short and leave the fields unset.
  if (w <= 0 || h <= 0 || colorspace < 0) return fail("JPEG header: truncated or corrupt");
  if (colorspace == TJCS_GRAY || subsamp == TJSAMP_GRAY) return fail("grayscale JPEG (the landmarks are found by colour)");
  if (colorspace != TJCS_YCbCr) {
    return fail(std::string("JPEG colour space is ") + (colorspace == TJCS_CMYK   ? "CMYK"
                                                         : colorspace == TJCS_YCCK ? "YCCK"
                                                         : colorspace == TJCS_RGB  ? "RGB"
                                                                                   : "unknown") +
                ", not YCbCr");
  }
  auto layout = jpeg_plane_layout(w, h, subsamp);
  if (!layout) return std::unexpected(layout.error());
  const JpegPlaneLayout& l = *layout;
  JpegPlanes p;
  p.width = w;
  p.height = h;
  p.chroma_width = l.chroma_width;
  p.chroma_height = l.chroma_height;
  p.y_stride = l.padded_width;
  p.chroma_stride = l.padded_chroma_width;
  p.y.resize(static_cast<std::size_t>(l.padded_width) * static_cast<std::size_t>(l.padded_height));
  p.cb.resize(static_cast<std::size_t>(l.padded_chroma_width) * static_cast<std::size_t>(l.padded_chroma_height));
  p.cr.resize(p.cb.size());
  unsigned char* planes[3] = {p.y.data(), p.cb.data(), p.cr.data()};
  int strides[3] = {p.y_stride, p.chroma_stride, p.chroma_stride};
  // TJFLAG_STOPONWARNING: a truncated or damaged stream is an error, not a grey-filled frame.
  // TJFLAG_LIMITSCANS: a progressive JPEG with absurdly many scans is refused (decode time bomb).
  if (tjDecompressToYUVPlanes(tj.get(), src, len, planes, w, strides, h, TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS) != 0) {
    return fail(std::string("corrupt or truncated JPEG: ") + tjGetErrorStr2(tj.get()));
  }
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

}  // namespace cdpr::vision
