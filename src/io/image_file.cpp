#include "cdpr/io/image_file.hpp"

#include <algorithm>
#include <array>
#include <new>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cdpr/io/frame_files.hpp"  // read_file_bytes

namespace cdpr::io {

namespace {

// The same bound as the JPEG decoder's (io::jpeg_plane_layout): a PNG header that claims a
// huge size is refused before OpenCV allocates for it.
constexpr long long kMaxPixels = 1LL << 26;
constexpr std::uint32_t kMaxSidePx = 16384;

bool is_jpeg(std::span<const std::uint8_t> b) { return b.size() >= 2 && b[0] == 0xFF && b[1] == 0xD8; }

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

// A chunk's type for a message: the file's bytes only when they are the four letters a type is
// (anything else could break the one-line message or its JSON).
std::string chunk_name(const std::uint8_t* t) {
  const auto letter = [](std::uint8_t c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); };
  if (!std::all_of(t, t + 4, letter)) return "a chunk of invalid type";
  return "chunk " + std::string(reinterpret_cast<const char*>(t), 4);
}

// A PNG's chunk structure (lengths, CRCs, IHDR first, IEND reached) and the size its IHDR
// declares, checked before OpenCV decodes it: libpng prints its own errors on stderr for a
// truncated or damaged file, which would break the one line per bad file. Non-PNG data passes.
Result<void> check_png(std::span<const std::uint8_t> b) {
  static constexpr std::uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() < 8 || !std::equal(kSig, kSig + 8, b.begin())) return {};
  std::size_t at = 8;
  for (bool first = true;; first = false) {
    if (b.size() - at < 12) return fail("truncated PNG (it ends before its IEND chunk)");
    const std::uint32_t len = be32(&b[at]);
    const std::string type = chunk_name(&b[at + 4]);
    if (len > 0x7fffffffu || b.size() - at - 12 < len) return fail("truncated PNG (it ends inside " + type + ")");
    if (crc32(&b[at + 4], len + 4) != be32(&b[at + 8 + len])) return fail("corrupt PNG (" + type + " fails its CRC)");
    if (first) {
      if (type != "chunk IHDR" || len != 13) return fail("corrupt PNG (no image header)");
      const std::uint32_t w = be32(&b[at + 8]), h = be32(&b[at + 12]);
      if (w > kMaxSidePx || h > kMaxSidePx || static_cast<long long>(w) * h > kMaxPixels) {
        return fail("PNG " + std::to_string(w) + "x" + std::to_string(h) + " is too large (at most 16384 px a side and 67 Mpx)");
      }
    }
    at += 12 + len;
    if (type == "chunk IEND") return {};
  }
}

// OpenCV reads the bytes in place (imdecode does not write its input).
cv::Mat as_mat(std::span<const std::uint8_t> b) {
  return cv::Mat(1, static_cast<int>(b.size()), CV_8UC1, const_cast<std::uint8_t*>(b.data()));
}

}  // namespace

Result<void> ImageFile::load(const std::string& path, bool want_bgr) {
  has_planes_ = false;
  bgr_.release();
  if (auto r = read_file_bytes(path, bytes_); !r) return r;  // the error names the file
  if (auto r = decode(bytes_, want_bgr); !r) return fail(path + ": " + r.error().message);
  return {};
}

Result<void> ImageFile::decode(std::span<const std::uint8_t> bytes, bool want_bgr) {
  has_planes_ = false;
  bgr_.release();
  if (bytes.empty()) return fail("empty file");
  if (bytes.size() > 0x7fffffffu) return fail("larger than 2 GB");
  // OpenCV reports some failures by exception; a library reports them as results.
  try {
    return is_jpeg(bytes) ? decode_jpeg(bytes, want_bgr) : decode_other(bytes);
  } catch (const cv::Exception& e) {
    return fail(std::string("OpenCV: ") + e.err);
  } catch (const std::bad_alloc&) {
    return fail("out of memory");
  }
}

Result<void> ImageFile::decode_jpeg(std::span<const std::uint8_t> bytes, bool want_bgr) {
  auto layout = decoder_.read_header(bytes);
  if (!layout) return std::unexpected(layout.error());
  // Measured by colour: a grayscale JPEG has none (the daemon's neutral chroma would only say
  // "no red landmark", which hides why).
  if (layout->gray) return fail("grayscale JPEG (the landmarks are found by colour)");
  if (!frame_ || frame_->max_width_px() < layout->width || frame_->max_height_px() < layout->height) {
    // Sized for this image, not for the bounding box of all so far: a tall image after a wide
    // one would otherwise ask for both extremes at once (16384 x 16384 x 3 planes).
    frame_.reset();  // the old buffers go before the new ones are allocated
    frame_ = std::make_unique<FrameBuffer>(layout->width, layout->height);
  }
  if (auto r = decoder_.decode(bytes, *frame_); !r) return r;
  has_planes_ = true;
  if (want_bgr) {
    bgr_ = cv::imdecode(as_mat(bytes), cv::IMREAD_COLOR);
    if (bgr_.empty()) return fail("JPEG decodes to planes but not to BGR");
  }
  return {};
}

Result<void> ImageFile::decode_other(std::span<const std::uint8_t> bytes) {
  if (auto r = check_png(bytes); !r) return r;
  cv::Mat raw;
  try {
    raw = cv::imdecode(as_mat(bytes), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    raw.release();
  }
  if (raw.empty()) return fail("not a readable image (or truncated)");
  if (raw.dims != 2) return fail("not a 2-D image");
  if (raw.cols > static_cast<int>(kMaxSidePx) || raw.rows > static_cast<int>(kMaxSidePx) ||
      static_cast<long long>(raw.cols) * raw.rows > kMaxPixels) {  // formats without a check above
    return fail("image " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) +
                " is too large (at most 16384 px a side and 67 Mpx)");
  }
  if (raw.channels() != 3 && raw.channels() != 4) {
    return fail(raw.channels() <= 2 ? std::string("grayscale image (the landmarks are found by colour)")
                                    : "expected a colour image (3 or 4 channels), got " + std::to_string(raw.channels()));
  }
  if (raw.depth() == CV_16U) {
    raw.convertTo(raw, CV_8U, 1.0 / 257.0);  // 65535 -> 255
  } else if (raw.depth() != CV_8U) {
    return fail("expected 8- or 16-bit pixels");
  }
  if (raw.channels() == 4) {
    cv::cvtColor(raw, bgr_, cv::COLOR_BGRA2BGR);  // alpha is not part of the scene
  } else {
    bgr_ = raw;
  }
  return {};
}

}  // namespace cdpr::io
