#include "cdpr/io/mjpeg_decoder.hpp"

#include <turbojpeg.h>

#include <cstring>
#include <string>

namespace cdpr::io {

MjpegDecoder::MjpegDecoder() : handle_(tjInitDecompress()) {}
MjpegDecoder::~MjpegDecoder() {
  if (handle_ != nullptr) tjDestroy(handle_);
}

Result<void> MjpegDecoder::decode(std::span<const std::uint8_t> jpeg, FrameBuffer& out) {
  auto r = decode_once(jpeg, out);
  if (!r && handle_ != nullptr) {
    // libturbojpeg 2.1 can leave a handle in a bad state after a failed header read or decode
    // (a good frame after a corrupt one then fails too); a fresh handle is cheap and rare.
    tjDestroy(handle_);
    handle_ = tjInitDecompress();
  }
  return r;
}

Result<void> MjpegDecoder::decode_once(std::span<const std::uint8_t> jpeg, FrameBuffer& out) {
  if (handle_ == nullptr) return fail("JPEG decoder could not be created");
  if (jpeg.size() < 4 || jpeg.size() > 0x7fffffffu) return fail("JPEG: " + std::to_string(jpeg.size()) + " bytes is not a JPEG image");
  const auto size = static_cast<unsigned long>(jpeg.size());
  int w = 0, h = 0, subsamp = -1, colorspace = -1;
  if (tjDecompressHeader3(handle_, jpeg.data(), size, &w, &h, &subsamp, &colorspace) != 0) {
    return fail(std::string("JPEG header: ") + tjGetErrorStr2(handle_));
  }
  if (colorspace != TJCS_YCbCr && colorspace != TJCS_GRAY) {
    return fail("JPEG: colour space " + std::to_string(colorspace) + " is not YCbCr or grayscale");
  }
  const bool gray = subsamp == TJSAMP_GRAY;
  const int cw = gray ? (w + 1) / 2 : tjPlaneWidth(1, w, subsamp);
  const int ch = gray ? (h + 1) / 2 : tjPlaneHeight(1, h, subsamp);
  if (cw <= 0 || ch <= 0 || !out.set_size(w, h, cw, ch)) {
    return fail("JPEG " + std::to_string(w) + "x" + std::to_string(h) + " does not fit the " +
                std::to_string(out.max_width_px()) + "x" + std::to_string(out.max_height_px()) + " frame buffers");
  }
  unsigned char* planes[3] = {out.y_data(), out.cb_data(), out.cr_data()};
  int strides[3] = {out.y_stride(), out.chroma_stride(), out.chroma_stride()};
  // STOPONWARNING: a truncated or damaged stream is a warning to libjpeg (it pads with grey);
  // for measurement a half-grey frame is wrong data, so it is an error here.
  // LIMITSCANS: refuse progressive JPEGs with absurd scan counts (decode time bomb).
  const int flags = TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS | TJFLAG_NOREALLOC;
  if (tjDecompressToYUVPlanes(handle_, jpeg.data(), size, planes, w, strides, h, flags) != 0) {
    return fail(std::string("JPEG decode: ") + tjGetErrorStr2(handle_));
  }
  if (gray) {
    for (int y = 0; y < ch; ++y) {
      std::memset(out.cb_data() + y * out.chroma_stride(), 128, static_cast<std::size_t>(cw));
      std::memset(out.cr_data() + y * out.chroma_stride(), 128, static_cast<std::size_t>(cw));
    }
  }
  return {};
}

}  // namespace cdpr::io
