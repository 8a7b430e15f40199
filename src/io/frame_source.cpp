#include "cdpr/io/frame_source.hpp"

#include <algorithm>
#include <cstdio>

namespace cdpr::io {

void SourceStatus::set_detail(std::string_view text) {
  const std::size_t n = std::min(text.size(), detail.size() - 1);
  std::copy_n(text.data(), n, detail.data());
  detail[n] = '\0';
}

std::string to_string(const SourceStatus& s) {
  switch (s.state) {
    case SourceStatus::State::ok:
      return "ok";
    case SourceStatus::State::opening:
      return "opening";
    case SourceStatus::State::reopening: {
      char head[64];
      std::snprintf(head, sizeof head, "reopening in %.1f s: ", s.seconds);
      return head + std::string(s.detail.data());
    }
    case SourceStatus::State::error:
      return "error: " + std::string(s.detail.data());
    case SourceStatus::State::ended:
      return "failed: the frame source ended";
    case SourceStatus::State::no_frames:
      return "no frames for " + std::to_string(static_cast<int>(s.seconds)) + " s";
  }
  return "?";
}

}  // namespace cdpr::io
