#include "cdpr/io/frame_pool.hpp"

#include <algorithm>
#include <bit>
#include <string>

namespace cdpr::io {

namespace {
int padded(int n) { return (std::max(n, 1) + FrameBuffer::kPadPx - 1) / FrameBuffer::kPadPx * FrameBuffer::kPadPx; }
}  // namespace

FrameBuffer::FrameBuffer(int max_width_px, int max_height_px)
    : max_width_px_(max_width_px),
      max_height_px_(max_height_px),
      stride_(padded(max_width_px)),
      rows_(padded(max_height_px)),
      y_(static_cast<std::size_t>(stride_) * static_cast<std::size_t>(rows_)),
      cb_(y_.size()),
      cr_(y_.size()) {}

bool FrameBuffer::set_size(int width_px, int height_px, int chroma_width_px, int chroma_height_px) {
  if (width_px <= 0 || height_px <= 0 || width_px > max_width_px_ || height_px > max_height_px_) return false;
  if (chroma_width_px <= 0 || chroma_height_px <= 0 || chroma_width_px > width_px || chroma_height_px > height_px) {
    return false;
  }
  width_px_ = width_px;
  height_px_ = height_px;
  chroma_width_px_ = chroma_width_px;
  chroma_height_px_ = chroma_height_px;
  return true;
}

YCbCrView FrameBuffer::view() const {
  YCbCrView v;
  v.y = PlaneView{y_.data(), width_px_, height_px_, stride_};
  v.cb = PlaneView{cb_.data(), chroma_width_px_, chroma_height_px_, stride_};
  v.cr = PlaneView{cr_.data(), chroma_width_px_, chroma_height_px_, stride_};
  return v;
}

Result<std::unique_ptr<FramePool>> FramePool::create(int count, int max_width_px, int max_height_px) {
  if (count < 1 || count > kMaxBuffers) {
    return fail("frame pool: " + std::to_string(count) + " buffers requested, expected 1 to 64");
  }
  if (max_width_px < 1 || max_height_px < 1 || max_width_px > 16384 || max_height_px > 16384) {
    return fail("frame pool: bad frame size " + std::to_string(max_width_px) + "x" + std::to_string(max_height_px));
  }
  std::vector<std::unique_ptr<FrameBuffer>> buffers;
  for (int i = 0; i < count; ++i) buffers.push_back(std::make_unique<FrameBuffer>(max_width_px, max_height_px));
  return std::unique_ptr<FramePool>(new FramePool(std::move(buffers)));
}

FramePool::FramePool(std::vector<std::unique_ptr<FrameBuffer>> buffers)
    : buffers_(std::move(buffers)),
      free_mask_(buffers_.size() == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << buffers_.size()) - 1) {}

std::optional<std::uint32_t> FramePool::acquire() {
  std::uint64_t m = free_mask_.load(std::memory_order_relaxed);
  while (m != 0) {
    const int i = std::countr_zero(m);
    // acquire: see everything the releasing thread wrote before it gave the buffer back.
    if (free_mask_.compare_exchange_weak(m, m & ~(std::uint64_t{1} << i), std::memory_order_acquire,
                                         std::memory_order_relaxed)) {
      return static_cast<std::uint32_t>(i);
    }
  }
  return std::nullopt;
}

void FramePool::release(std::uint32_t handle) {
  free_mask_.fetch_or(std::uint64_t{1} << handle, std::memory_order_release);
}

int FramePool::available() const { return std::popcount(free_mask_.load(std::memory_order_relaxed)); }

}  // namespace cdpr::io
