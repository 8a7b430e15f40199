// Test images for the frame-source tests: seeded synthetic BGR scenes (smooth gradients and
// red squares, like the robot's landmarks), JPEG encoding with libturbojpeg, and a minimal PNG
// writer (stored deflate blocks) so the tests need no OpenCV headers.
#pragma once

#include <turbojpeg.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace cdpr::test {

struct Bgr {
  int width = 0, height = 0;
  std::vector<std::uint8_t> px;  // packed BGR, stride width*3
  std::uint8_t* at(int x, int y) { return &px[static_cast<std::size_t>((y * width + x) * 3)]; }
};

inline Bgr synthetic_scene(int w, int h, int seed) {
  Bgr img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w * h * 3))};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.at(x, y);
      p[0] = static_cast<std::uint8_t>((x * 200) / w + 20);
      p[1] = static_cast<std::uint8_t>((y * 180) / h + 30);
      p[2] = static_cast<std::uint8_t>(((x + y + seed * 7) * 90) / (w + h) + 60);
    }
  }
  const int s = w / 6, cx = (w / 3 + seed * 5) % (w - s), cy = h / 3;
  for (int y = cy; y < cy + s && y < h; ++y) {
    for (int x = cx; x < cx + s; ++x) {
      std::uint8_t* p = img.at(x, y);
      p[0] = 30;
      p[1] = 25;
      p[2] = 210;
    }
  }
  return img;
}

inline std::vector<std::uint8_t> encode_jpeg(const Bgr& img, int subsamp, int quality = 95) {
  tjhandle h = tjInitCompress();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  std::vector<std::uint8_t> bytes;
  if (subsamp == TJSAMP_GRAY) {
    std::vector<std::uint8_t> gray(static_cast<std::size_t>(img.width * img.height));
    for (std::size_t i = 0; i < gray.size(); ++i) gray[i] = img.px[i * 3 + 1];
    if (tjCompress2(h, gray.data(), img.width, img.width, img.height, TJPF_GRAY, &out, &size, subsamp, quality,
                    TJFLAG_ACCURATEDCT) == 0) {
      bytes.assign(out, out + size);
    }
  } else if (tjCompress2(h, img.px.data(), img.width, img.width * 3, img.height, TJPF_BGR, &out, &size, subsamp,
                         quality, TJFLAG_ACCURATEDCT) == 0) {
    bytes.assign(out, out + size);
  }
  tjFree(out);
  tjDestroy(h);
  return bytes;
}

inline std::uint32_t crc32(const std::uint8_t* d, std::size_t n, std::uint32_t c = 0xffffffffu) {
  for (std::size_t i = 0; i < n; ++i) {
    c ^= d[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c;
}

inline std::vector<std::uint8_t> encode_png(const Bgr& img) {
  std::vector<std::uint8_t> raw;  // filter byte 0 + RGB per row
  for (int y = 0; y < img.height; ++y) {
    raw.push_back(0);
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = &img.px[static_cast<std::size_t>((y * img.width + x) * 3)];
      raw.insert(raw.end(), {p[2], p[1], p[0]});
    }
  }
  std::vector<std::uint8_t> z{0x78, 0x01};
  std::uint32_t a = 1, b = 0;
  for (auto v : raw) {
    a = (a + v) % 65521;
    b = (b + a) % 65521;
  }
  for (std::size_t at = 0; at < raw.size() || at == 0; at += 65535) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - at);
    z.push_back(at + n >= raw.size() ? 1 : 0);
    z.insert(z.end(), {static_cast<std::uint8_t>(n), static_cast<std::uint8_t>(n >> 8), static_cast<std::uint8_t>(~n),
                       static_cast<std::uint8_t>(~n >> 8)});
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(at), raw.begin() + static_cast<std::ptrdiff_t>(at + n));
    if (n == 0) break;
  }
  const std::uint32_t adler = (b << 16) | a;
  for (int i = 3; i >= 0; --i) z.push_back(static_cast<std::uint8_t>(adler >> (8 * i)));
  std::vector<std::uint8_t> png{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    const auto n = static_cast<std::uint32_t>(data.size());
    for (int i = 3; i >= 0; --i) png.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
    std::vector<std::uint8_t> td(type, type + 4);
    td.insert(td.end(), data.begin(), data.end());
    png.insert(png.end(), td.begin(), td.end());
    const std::uint32_t c = ~crc32(td.data(), td.size());
    for (int i = 3; i >= 0; --i) png.push_back(static_cast<std::uint8_t>(c >> (8 * i)));
  };
  const auto w = static_cast<std::uint32_t>(img.width), h = static_cast<std::uint32_t>(img.height);
  chunk("IHDR", {static_cast<std::uint8_t>(w >> 24), static_cast<std::uint8_t>(w >> 16), static_cast<std::uint8_t>(w >> 8),
                 static_cast<std::uint8_t>(w), static_cast<std::uint8_t>(h >> 24), static_cast<std::uint8_t>(h >> 16),
                 static_cast<std::uint8_t>(h >> 8), static_cast<std::uint8_t>(h), 8, 2, 0, 0, 0});
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

inline void write_bytes(const std::string& path, const std::vector<std::uint8_t>& b) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace cdpr::test
