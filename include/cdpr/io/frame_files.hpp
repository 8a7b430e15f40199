// Recorded frames replayed as a FrameSource: a directory (its *.jpg, *.jpeg, *.png in name
// order) or a list of files, at a set rate (absolute-time pacing, so no drift), optionally
// looping. JPEGs (told by their bytes, not their names) decode with the MJPEG decoder exactly as
// camera frames do; PNGs are read with OpenCV and converted with bgr_to_ycbcr420. The capture timestamp is when a frame is
// delivered; the sequence counts delivered frames. The JPEG byte buffer is reused (it grows
// to the largest file once); PNG decoding allocates (a replay convenience, not the camera path).
// Threads: the capture thread.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "cdpr/io/frame_source.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"

namespace cdpr::io {

struct FrameFilesOptions {
  double rate_hz = 30.0;  ///< 0 = no pacing (as fast as grab() is called)
  bool loop = true;
};

class FrameFiles final : public FrameSource {
 public:
  /// `path` is a directory or one image file; an empty directory or missing path is an error.
  static Result<std::unique_ptr<FrameFiles>> open(const std::string& path, FrameFilesOptions options);
  static Result<std::unique_ptr<FrameFiles>> open(std::vector<std::string> files, FrameFilesOptions options);

  Result<GrabStatus> grab(FrameBuffer& into, double timeout_s) override;
  std::string describe() const override;
  const std::vector<std::string>& files() const { return files_; }

 private:
  FrameFiles(std::vector<std::string> files, FrameFilesOptions options);
  Result<void> load(const std::string& file, FrameBuffer& into);

  std::vector<std::string> files_;
  FrameFilesOptions options_;
  std::size_t next_ = 0;
  std::uint64_t sequence_ = 0;
  std::int64_t next_due_ns_ = 0;
  std::vector<std::uint8_t> bytes_;
  MjpegDecoder decoder_;
};

/// One frame file's bytes into `into`, as FrameFiles delivers it: a JPEG (told by its bytes)
/// with `decoder`, anything else through OpenCV to BGR, then 4:2:0 (bgr_to_ycbcr420).
Result<void> decode_frame_file(std::span<const std::uint8_t> bytes, MjpegDecoder& decoder, FrameBuffer& into);

/// Reads a whole file into `bytes` (reusing its capacity).
Result<void> read_file_bytes(const std::string& path, std::vector<std::uint8_t>& bytes);

}  // namespace cdpr::io
