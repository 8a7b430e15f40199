#include "cdpr/vision/jpeg_planes.hpp"

#include <fstream>
#include <iterator>
#include <memory>

#include <turbojpeg.h>

namespace cdpr::vision {

YCbCrView JpegPlanes::view() const {
  YCbCrView v;
  v.y = {y.data(), width, height, width};
  v.cb = {cb.data(), chroma_width, chroma_height, chroma_width};
  v.cr = {cr.data(), chroma_width, chroma_height, chroma_width};
  return v;
}

Result<JpegPlanes> decode_jpeg_planes(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8) return fail("not a JPEG (no SOI marker)");
  std::unique_ptr<void, int (*)(tjhandle)> tj(tjInitDecompress(), tjDestroy);
  if (!tj) return fail("cannot initialise the JPEG decoder");
  int w = 0, h = 0, subsamp = 0, colorspace = 0;
  auto* src = const_cast<unsigned char*>(bytes.data());  // turbojpeg's API is not const-correct
  const auto len = static_cast<unsigned long>(bytes.size());
  if (tjDecompressHeader3(tj.get(), src, len, &w, &h, &subsamp, &colorspace) != 0) {
    return fail(std::string("corrupt JPEG header: ") + tjGetErrorStr2(tj.get()));
  }
  if (w <= 0 || h <= 0) return fail("JPEG has zero size");
  if (colorspace != TJCS_YCbCr || (subsamp != TJSAMP_420 && subsamp != TJSAMP_422 && subsamp != TJSAMP_444)) {
    return fail("JPEG is not colour YCbCr 4:2:0, 4:2:2 or 4:4:4");
  }
  JpegPlanes p;
  p.width = w;
  p.height = h;
  p.chroma_width = tjPlaneWidth(1, w, subsamp);
  p.chroma_height = tjPlaneHeight(1, h, subsamp);
  p.y.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  p.cb.resize(static_cast<std::size_t>(p.chroma_width) * static_cast<std::size_t>(p.chroma_height));
  p.cr.resize(p.cb.size());
  unsigned char* planes[3] = {p.y.data(), p.cb.data(), p.cr.data()};
  int strides[3] = {w, p.chroma_width, p.chroma_width};
  // TJFLAG_STOPONWARNING: a truncated or damaged stream is an error, not a grey-filled frame.
  if (tjDecompressToYUVPlanes(tj.get(), src, len, planes, w, strides, h, TJFLAG_STOPONWARNING) != 0) {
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
