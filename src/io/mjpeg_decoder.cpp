#include "cdpr/io/mjpeg_decoder.hpp"

#include <turbojpeg.h>

#include <cstring>
#include <string>

#include "mjpeg_windows.hpp"

namespace cdpr::io {

MjpegDecoder::MjpegDecoder() : handle_(tjInitDecompress()) {}
MjpegDecoder::~MjpegDecoder() {
  if (handle_ != nullptr) tjDestroy(handle_);
}

void MjpegDecoder::reset_handle() {
  // libturbojpeg 2.1 can leave a handle in a bad state after a failed header read or decode
  // (a good frame after a corrupt one then fails too); a fresh handle is cheap and rare.
  if (handle_ != nullptr) tjDestroy(handle_);
  handle_ = tjInitDecompress();
}

Result<JpegPlaneLayout> MjpegDecoder::read_header(std::span<const std::uint8_t> jpeg) {
  auto r = header_once(jpeg);
  if (!r) reset_handle();
  return r;
}

Result<void> MjpegDecoder::decode(std::span<const std::uint8_t> jpeg, FrameBuffer& out) {
  auto r = decode_once(jpeg, out);
  if (!r) reset_handle();
  return r;
}

Result<void> MjpegDecoder::decode_into(std::span<const std::uint8_t> jpeg, const JpegPlaneLayout& l, const PlaneTargets& out) {
  if (handle_ == nullptr) return fail("JPEG decoder could not be created");
  if (jpeg.size() > 0x7fffffffu) return fail("JPEG larger than 2 GB");
  unsigned char* planes[3] = {out.y, out.cb, out.cr};
  int strides[3] = {out.y_stride, out.chroma_stride, out.chroma_stride};
  // STOPONWARNING: a truncated or damaged stream is a warning to libjpeg (it pads with grey);
  // for measurement a half-grey frame is wrong data, so it is an error here.
  // LIMITSCANS: refuse progressive JPEGs with absurd scan counts (decode time bomb).
  // NOREALLOC: the planes are the caller's; the decoder never replaces them.
  const int flags = TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS | TJFLAG_NOREALLOC;
  if (tjDecompressToYUVPlanes(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), planes, l.width, strides,
                              l.height, flags) != 0) {
    const std::string why = tjGetErrorStr2(handle_);
    reset_handle();
    return fail("corrupt or truncated JPEG: " + why);
  }
  return {};
}

Result<JpegPlaneLayout> MjpegDecoder::header_once(std::span<const std::uint8_t> jpeg) {
  if (handle_ == nullptr) return fail("JPEG decoder could not be created");
  if (jpeg.size() < 4 || jpeg.size() > 0x7fffffffu) return fail("JPEG: " + std::to_string(jpeg.size()) + " bytes is not a JPEG image");
  if (jpeg[0] != 0xFF || jpeg[1] != 0xD8) return fail("not a JPEG (no start-of-image marker)");
  int w = 0, h = 0, subsamp = -1, colorspace = -1;
  if (tjDecompressHeader3(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), &w, &h, &subsamp, &colorspace) != 0) {
    return fail(std::string("JPEG header: ") + tjGetErrorStr2(handle_));
  }
  // libjpeg-turbo 2.1 can accept a header cut short and leave the fields unset.
  if (w <= 0 || h <= 0 || colorspace < 0) return fail("JPEG header: truncated or corrupt");
  if (colorspace == TJCS_CMYK || colorspace == TJCS_YCCK) {
    return fail(std::string(colorspace == TJCS_CMYK ? "CMYK" : "YCCK") + " JPEG (a print format; cameras give YCbCr)");
  }
  if (colorspace != TJCS_YCbCr && colorspace != TJCS_GRAY) {
    return fail("JPEG: colour space " + std::to_string(colorspace) + " is not YCbCr or grayscale");
  }
  return jpeg_plane_layout(w, h, subsamp);
}

Result<void> MjpegDecoder::decode_once(std::span<const std::uint8_t> jpeg, FrameBuffer& out) {
  auto layout = header_once(jpeg);
  if (!layout) return std::unexpected(layout.error());
  const JpegPlaneLayout& l = *layout;
  const int w = l.width, h = l.height;
  const int cw = l.gray ? (w + 1) / 2 : l.chroma_width;
  const int ch = l.gray ? (h + 1) / 2 : l.chroma_height;
  // The decoder writes the padded planes: they must fit the buffer's rows and stride, not
  // only the visible size (an odd-sized 4:2:0 frame as large as the buffer writes one more
  // row and column than it shows).
  const bool room = l.padded_width <= out.y_stride() && l.padded_height <= out.rows() &&
                    l.padded_chroma_width <= out.chroma_stride() && l.padded_chroma_height <= out.rows();
  if (!room || !out.set_size(w, h, cw, ch)) {
    return fail("JPEG " + std::to_string(w) + "x" + std::to_string(h) + " does not fit the " +
                std::to_string(out.max_width_px()) + "x" + std::to_string(out.max_height_px()) + " frame buffers");
  }
  auto done = decode_into(jpeg, l, PlaneTargets{out.y_data(), out.cb_data(), out.cr_data(), out.y_stride(), out.chroma_stride()});
  if (!done) return done;
  if (l.gray) {
    for (int y = 0; y < ch; ++y) {
      std::memset(out.cb_data() + y * out.chroma_stride(), 128, static_cast<std::size_t>(cw));
      std::memset(out.cr_data() + y * out.chroma_stride(), 128, static_cast<std::size_t>(cw));
    }
  }
  return {};
}

}  // namespace cdpr::io
