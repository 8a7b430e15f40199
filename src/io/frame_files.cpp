#include "cdpr/io/frame_files.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cdpr/core/clock.hpp"
#include "cdpr/io/yuv.hpp"

namespace cdpr::io {

namespace fs = std::filesystem;

namespace {

std::string lower_extension(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

bool is_jpeg(const std::string& p) {
  const auto e = lower_extension(p);
  return e == ".jpg" || e == ".jpeg";
}
bool is_image(const std::string& p) { return is_jpeg(p) || lower_extension(p) == ".png"; }

}  // namespace

Result<void> read_file_bytes(const std::string& path, std::vector<std::uint8_t>& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return fail(path + ": " + std::strerror(errno));
  bytes.clear();
  std::uint8_t chunk[65536];
  for (;;) {
    const std::size_t n = std::fread(chunk, 1, sizeof chunk, f);
    bytes.insert(bytes.end(), chunk, chunk + n);
    if (n < sizeof chunk) break;
  }
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return fail(path + ": read error");
  return {};
}

Result<std::unique_ptr<FrameFiles>> FrameFiles::open(const std::string& path, FrameFilesOptions options) {
  std::error_code ec;
  if (path.empty()) return fail("frame files: no path given");
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(path, ec)) {
      if (e.is_regular_file(ec) && is_image(e.path().string())) files.push_back(e.path().string());
    }
    if (ec) return fail(path + ": " + ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty()) return fail(path + ": no .jpg, .jpeg or .png files");
    return open(std::move(files), options);
  }
  if (!fs::exists(path, ec)) return fail(path + ": no such file or directory");
  return open(std::vector<std::string>{path}, options);
}

Result<std::unique_ptr<FrameFiles>> FrameFiles::open(std::vector<std::string> files, FrameFilesOptions options) {
  if (files.empty()) return fail("frame files: the list is empty");
  if (!(options.rate_hz >= 0) || !std::isfinite(options.rate_hz)) return fail("frame files: bad rate");
  for (const auto& f : files) {
    if (!is_image(f)) return fail(f + ": not a .jpg, .jpeg or .png file");
  }
  return std::unique_ptr<FrameFiles>(new FrameFiles(std::move(files), options));
}

FrameFiles::FrameFiles(std::vector<std::string> files, FrameFilesOptions options)
    : files_(std::move(files)), options_(options) {}

std::string FrameFiles::describe() const {
  return "files " + std::to_string(files_.size()) + " images from " + fs::path(files_.front()).parent_path().string() +
         (options_.loop ? " (loop)" : "");
}

Result<void> decode_frame_file(std::span<const std::uint8_t> bytes, MjpegDecoder& decoder, FrameBuffer& into) {
  // By content, not by name: a PNG saved as .jpg is still a frame.
  if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8) return decoder.decode(bytes, into);
  if (bytes.empty()) return fail("empty file");
  if (bytes.size() > 0x7fffffffu) return fail("larger than 2 GB");
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data()));
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(raw, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return fail(std::string("OpenCV: ") + e.err);
  }
  if (bgr.empty()) return fail("not a readable JPEG or PNG image");
  return bgr_to_ycbcr420(bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step[0]), into);
}

Result<void> FrameFiles::load(const std::string& file, FrameBuffer& into) {
  if (auto r = read_file_bytes(file, bytes_); !r) return r;
  if (auto r = decode_frame_file(bytes_, decoder_, into); !r) return fail(file + ": " + r.error().message);
  return {};
}

Result<GrabStatus> FrameFiles::grab(FrameBuffer& into, double timeout_s) {
  if (next_ >= files_.size()) {
    if (!options_.loop) return GrabStatus::end;
    next_ = 0;
  }
  // A replayed frame is "captured" at its slot in the replay schedule, as a camera's frame is
  // exposed before it is decoded: decode time never shifts the timestamps.
  std::int64_t release_ns = -1;
  if (options_.rate_hz > 0) {
    const std::int64_t now = monotonic_now_ns();
    if (next_due_ns_ == 0) next_due_ns_ = now;
    const std::int64_t wait_ns = next_due_ns_ - now;
    const auto timeout_ns = static_cast<std::int64_t>(std::max(0.0, timeout_s) * 1e9);
    if (wait_ns > timeout_ns) {
      sleep_until_ns(now + timeout_ns);
      return GrabStatus::timeout;
    }
    if (wait_ns > 0) sleep_until_ns(next_due_ns_);
    release_ns = next_due_ns_;
    const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / options_.rate_hz));
    next_due_ns_ += period_ns;
    // After a long stall (consumer or disk) restart the schedule instead of bursting to catch up.
    const std::int64_t after = monotonic_now_ns();
    if (next_due_ns_ < after - period_ns) next_due_ns_ = after;
  }
  const std::string& file = files_[next_++];
  if (release_ns < 0) release_ns = monotonic_now_ns();
  auto r = load(file, into);
  into.capture_ns = release_ns;
  into.sequence = sequence_++;
  if (!r) return std::unexpected(r.error());
  return GrabStatus::frame;
}

}  // namespace cdpr::io
