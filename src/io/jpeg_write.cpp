// jpeg_write.hpp. The standard Huffman tables are taken from a JPEG that libjpeg-turbo encodes
// itself (once, at first use): without TJFLAG_OPTIMIZE it writes exactly the tables of ITU T.81
// K.3, so there is no hand-typed copy of the 400 table bytes to get wrong.
#include "cdpr/io/jpeg_write.hpp"

#include <turbojpeg.h>

#include <cstring>
#include <memory>
#include <optional>
#include <string>

namespace cdpr::io {

namespace {

constexpr std::uint8_t kSoi = 0xD8, kSos = 0xDA, kDht = 0xC4, kEoi = 0xD9;

struct Segment {
  std::uint8_t marker;
  std::size_t begin, end;  // [begin, end): the marker's 0xFF through the end of its payload
};

/// The header segments up to and including the first SOS marker (the SOS segment's end is its
/// header's end); nullopt when the bytes are not a JPEG or the header is cut short.
std::optional<std::vector<Segment>> header_segments(std::span<const std::uint8_t> j) {
  if (j.size() < 4 || j[0] != 0xFF || j[1] != kSoi) return std::nullopt;
  std::vector<Segment> out;
  std::size_t i = 2;
  while (i + 4 <= j.size()) {
    if (j[i] != 0xFF) return std::nullopt;
    const std::uint8_t marker = j[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == kEoi || (marker >= 0xD0 && marker <= 0xD7)) return std::nullopt;  // no scan
    const std::size_t length = static_cast<std::size_t>(j[i + 2]) << 8 | j[i + 3];
    if (length < 2 || i + 2 + length > j.size()) return std::nullopt;
    out.push_back({marker, i, i + 2 + length});
    if (marker == kSos) return out;
    i += 2 + length;
  }
  return std::nullopt;
}

struct TjFree {
  void operator()(unsigned char* p) const { tjFree(p); }
};
struct TjDestroy {
  void operator()(void* h) const { tjDestroy(h); }
};

// The DHT segments libjpeg-turbo writes with its default (standard) tables.
Result<std::vector<std::uint8_t>> standard_dht_segments() {
  std::unique_ptr<void, TjDestroy> tj(tjInitCompress());
  if (!tj) return fail("JPEG encoder: cannot start libturbojpeg");
  unsigned char grey[16 * 16 * 3];
  std::memset(grey, 128, sizeof grey);
  unsigned char* raw = nullptr;
  unsigned long size = 0;
  if (tjCompress2(tj.get(), grey, 16, 0, 16, TJPF_BGR, &raw, &size, TJSAMP_420, 75, 0) != 0) {
    return fail(std::string("JPEG encoder: ") + tjGetErrorStr2(tj.get()));
  }
  std::unique_ptr<unsigned char, TjFree> jpeg(raw);
  const std::span<const std::uint8_t> bytes(jpeg.get(), size);
  const auto segments = header_segments(bytes);
  std::vector<std::uint8_t> dht;
  if (segments) {
    for (const Segment& s : *segments) {
      if (s.marker == kDht) dht.insert(dht.end(), bytes.begin() + static_cast<std::ptrdiff_t>(s.begin), bytes.begin() + static_cast<std::ptrdiff_t>(s.end));
    }
  }
  if (dht.empty()) return fail("JPEG encoder: libturbojpeg wrote no Huffman tables");
  return dht;
}

}  // namespace

bool jpeg_has_huffman_tables(std::span<const std::uint8_t> jpeg) {
  const auto segments = header_segments(jpeg);
  if (!segments) return false;
  for (const Segment& s : *segments) {
    if (s.marker == kDht) return true;
  }
  return false;
}

Result<std::vector<std::uint8_t>> with_huffman_tables(std::span<const std::uint8_t> jpeg) {
  const auto segments = header_segments(jpeg);
  if (!segments) return fail("not a JPEG, or its header is cut short");
  std::vector<std::uint8_t> out(jpeg.begin(), jpeg.end());
  if (jpeg_has_huffman_tables(jpeg)) return out;
  static const Result<std::vector<std::uint8_t>> standard = standard_dht_segments();
  if (!standard) return std::unexpected(standard.error());
  const auto sos = static_cast<std::ptrdiff_t>(segments->back().begin);
  out.insert(out.begin() + sos, standard->begin(), standard->end());
  return out;
}

Result<std::vector<std::uint8_t>> encode_jpeg_planes(const YCbCrView& p, int quality) {
  if (p.y.empty() || p.cb.empty() || p.cr.empty()) return fail("JPEG encoder: no image");
  if (quality < 1 || quality > 100) return fail("JPEG encoder: quality " + std::to_string(quality) + " is outside 1-100");
  const bool half_w = p.cb.width < p.y.width, half_h = p.cb.height < p.y.height;
  const int subsamp = half_w ? (half_h ? TJSAMP_420 : TJSAMP_422) : (half_h ? TJSAMP_440 : TJSAMP_444);
  std::unique_ptr<void, TjDestroy> tj(tjInitCompress());
  if (!tj) return fail("JPEG encoder: cannot start libturbojpeg");
  const unsigned char* planes[3] = {p.y.data, p.cb.data, p.cr.data};
  const int strides[3] = {static_cast<int>(p.y.stride), static_cast<int>(p.cb.stride), static_cast<int>(p.cr.stride)};
  unsigned char* raw = nullptr;
  unsigned long size = 0;
  if (tjCompressFromYUVPlanes(tj.get(), planes, p.y.width, strides, p.y.height, subsamp, &raw, &size, quality, 0) != 0) {
    return fail(std::string("JPEG encoder: ") + tjGetErrorStr2(tj.get()));
  }
  std::unique_ptr<unsigned char, TjFree> jpeg(raw);
  return std::vector<std::uint8_t>(jpeg.get(), jpeg.get() + size);
}

}  // namespace cdpr::io
