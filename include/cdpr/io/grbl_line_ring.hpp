// A fixed-capacity FIFO of G-code lines for the grbl link: the host queue and the lines in
// flight. Storage is allocated once at construction; push/pop never allocate. One thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <vector>

namespace cdpr::io {

/// Longest line the link sends, with its '\n' (grbl's line buffer holds 80 characters).
inline constexpr std::size_t kGrblMaxLineBytes = 96;

struct GrblLineSlot {
  char text[kGrblMaxLineBytes];
  std::uint16_t len = 0;  ///< including the '\n'
  bool wait_idle = false; ///< a G4 P0 marker
  std::uint64_t seq = 0;
  double sent_s = 0;
  std::string_view view() const { return {text, len > 0 ? len - 1u : 0u}; }  ///< without '\n'
};

class GrblLineRing {
 public:
  explicit GrblLineRing(std::size_t capacity) : slots_(capacity) {}
  std::size_t size() const { return count_; }
  std::size_t capacity() const { return slots_.size(); }
  bool empty() const { return count_ == 0; }
  bool full() const { return count_ == slots_.size(); }
  GrblLineSlot& front() { return slots_[head_]; }
  const GrblLineSlot& front() const { return slots_[head_]; }
  /// The slot to fill; commit with push_back(). Only when !full().
  GrblLineSlot& next_slot() { return slots_[(head_ + count_) % slots_.size()]; }
  void push_back() { ++count_; }
  void pop_front() {
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }
  void clear() { head_ = count_ = 0; }

 private:
  std::vector<GrblLineSlot> slots_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

}  // namespace cdpr::io
