// Compression of rendered frames. OpenCV 4.6 has no IMWRITE_JPEG_SAMPLING_FACTOR; its encoder
// keeps libjpeg's default sampling, which is 4:2:0 (2x2 luma, 1x1 chroma) as webcams send it.
// The scene tests check the SOF0 sampling factors of the bytes.
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/sim/scene.hpp"

namespace cdpr::sim {

namespace {

Result<cv::Mat> wrap(const Image& image) {
  if (image.width <= 0 || image.height <= 0) return fail("image is empty");
  if (image.bgr.size() != static_cast<std::size_t>(image.width) * image.height * 3) {
    return fail("image data size does not match width x height x 3");
  }
  return cv::Mat(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.bgr.data()));
}

}  // namespace

Result<std::vector<std::uint8_t>> encode_jpeg(const Image& image, int quality) {
  if (quality < 1 || quality > 100) return fail("JPEG quality must be 1..100, got " + std::to_string(quality));
  auto m = wrap(image);
  if (!m) return std::unexpected(m.error());
  std::vector<std::uint8_t> out;
  // Optimised Huffman tables: smaller files, same pixels, still deterministic.
  if (!cv::imencode(".jpg", *m, out, {cv::IMWRITE_JPEG_QUALITY, quality, cv::IMWRITE_JPEG_OPTIMIZE, 1})) {
    return fail("JPEG encoding failed");
  }
  return out;
}

Result<std::vector<std::uint8_t>> encode_png(const Image& image) {
  auto m = wrap(image);
  if (!m) return std::unexpected(m.error());
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", *m, out)) return fail("PNG encoding failed");
  return out;
}

}  // namespace cdpr::sim
