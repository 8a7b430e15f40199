// Compression of rendered frames. OpenCV 4.6 has no IMWRITE_JPEG_SAMPLING_FACTOR (it came in
// 4.7); its encoder keeps libjpeg's default sampling, which is 4:2:0 (2x2 luma, 1x1 chroma) as
// webcams send it. libturbojpeg gives 4:2:2 too (what many webcams' MJPEG is). The scene tests
// check the SOF sampling factors of the bytes.
#include <memory>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/imgcodecs.hpp>
#include <turbojpeg.h>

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

namespace {

#if CV_VERSION_MAJOR > 4 || (CV_VERSION_MAJOR == 4 && CV_VERSION_MINOR >= 7)
constexpr bool kOpenCvSamplingFactor = true;
#else
constexpr bool kOpenCvSamplingFactor = false;
#endif

Result<std::vector<std::uint8_t>> encode_opencv(const cv::Mat& m, const JpegOptions& o) {
  std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, o.quality, cv::IMWRITE_JPEG_OPTIMIZE, 1};
  if (o.subsampling == 422) {
    if constexpr (!kOpenCvSamplingFactor) {
      return fail("OpenCV " CV_VERSION " cannot encode JPEG 4:2:2 (no IMWRITE_JPEG_SAMPLING_FACTOR); use turbojpeg");
    } else {
#if CV_VERSION_MAJOR > 4 || (CV_VERSION_MAJOR == 4 && CV_VERSION_MINOR >= 7)
      params.insert(params.end(), {cv::IMWRITE_JPEG_SAMPLING_FACTOR, cv::IMWRITE_JPEG_SAMPLING_FACTOR_422});
#endif
    }
  }
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".jpg", m, out, params)) return fail("JPEG encoding failed");
  return out;
}

Result<std::vector<std::uint8_t>> encode_turbojpeg(const Image& image, const JpegOptions& o) {
  const std::unique_ptr<void, int (*)(tjhandle)> tj(tjInitCompress(), tjDestroy);
  if (!tj) return fail("turbojpeg: " + std::string(tjGetErrorStr()));
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const int samp = o.subsampling == 422 ? TJSAMP_422 : TJSAMP_420;
  const int rc = tjCompress2(tj.get(), image.bgr.data(), image.width, 0, image.height, TJPF_BGR, &buf, &size, samp,
                             o.quality, 0);
  const std::unique_ptr<unsigned char, void (*)(unsigned char*)> owned(buf, tjFree);
  if (rc != 0) return fail("turbojpeg: JPEG encoding failed: " + std::string(tjGetErrorStr2(tj.get())));
  return std::vector<std::uint8_t>(buf, buf + size);
}

}  // namespace

Result<std::vector<std::uint8_t>> encode_jpeg(const Image& image, const JpegOptions& options) {
  if (options.quality < 1 || options.quality > 100) {
    return fail("JPEG quality must be 1..100, got " + std::to_string(options.quality));
  }
  if (options.subsampling != 420 && options.subsampling != 422) {
    return fail("JPEG subsampling must be 420 or 422, got " + std::to_string(options.subsampling));
  }
  auto m = wrap(image);
  if (!m) return std::unexpected(m.error());
  if (options.encoder == JpegOptions::Encoder::opencv) return encode_opencv(*m, options);
  return encode_turbojpeg(image, options);
}

Result<std::vector<std::uint8_t>> encode_png(const Image& image) {
  auto m = wrap(image);
  if (!m) return std::unexpected(m.error());
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", *m, out)) return fail("PNG encoding failed");
  return out;
}

}  // namespace cdpr::sim
