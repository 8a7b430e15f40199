// The image thread (cdpr-image) of the daemon (daemon_impl.hpp): the newest frame copy of the
// ImageTap encoded as a JPEG and published on CDPR_IMAGE, at a low priority (nice +10) so the
// encoding never takes the processor from the frame path. Its own LCM bus: a Bus belongs to
// one thread.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <thread>

#include <cdpr/image_t.hpp>

#include "cdpr/io/jpeg_write.hpp"
#include "cdpr/io/mjpeg_decoder.hpp"
#include "cdpr/io/lcm_channels.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace {

constexpr int kJpegQuality = 80;

void fill(cdpr::image_t& m, const ImageCopy& c, std::vector<std::uint8_t>&& jpeg) {
  m.utime = io::monotonic_now_ns() / 1000;
  m.frame_utime = c.capture_ns / 1000;
  m.frame_sequence = static_cast<std::int64_t>(c.sequence);
  m.frame_width_px = c.frame_width_px;
  m.frame_height_px = c.frame_height_px;
  m.width_px = c.width_px;
  m.height_px = c.height_px;
  m.step = c.step;
  m.size = static_cast<std::int32_t>(jpeg.size());
  m.jpeg = std::move(jpeg);
}

}  // namespace

// image thread
void Daemon::Impl::run_image() {
  name_this_thread("cdpr-image");
  lower_this_threads_priority();
  auto image_bus = io::open_lcm_bus(options.lcm_url);
  if (!image_bus) {
    std::fprintf(stderr, "cdpr-servod: CDPR_IMAGE not published: LCM %s: %s\n", options.lcm_url.c_str(),
                 image_bus.error().message.c_str());
    return;
  }
  cdpr::image_t msg;
  msg.instance_id = instance_id;
  std::vector<std::uint8_t> scratch;
  // For frames handed over as JPEG: decoded whole here, at low priority, then decimated.
  io::MjpegDecoder decoder;
  io::FrameBuffer decoded(pipe->pool->buffer(0).max_width_px(), pipe->pool->buffer(0).max_height_px());
  ImageCopy from_jpeg = ImageCopy::sized(decoded.max_width_px(), decoded.max_height_px());
  while (!stop_pipeline.load(std::memory_order_relaxed)) {
    const ImageCopy* copy = image_tap->take();
    if (copy == nullptr) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    if (copy->is_jpeg) {
      const std::span<const std::uint8_t> bytes(copy->jpeg.data(), copy->jpeg_size);
      if (!decoder.decode(bytes, decoded) || !from_jpeg.copy_planes(decoded.view())) continue;
      from_jpeg.capture_ns = copy->capture_ns;
      from_jpeg.sequence = copy->sequence;
      copy = &from_jpeg;
    }
    auto jpeg = io::encode_jpeg_planes(copy->view(), kJpegQuality);
    if (!jpeg) continue;  // an empty copy: nothing to show
    fill(msg, *copy, std::move(*jpeg));
    (void)io::publish_message(**image_bus, io::kImageChannel, msg, scratch);
  }
}

}  // namespace cdpr::runtime
