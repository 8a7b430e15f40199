// Cache-line size used to pad lock-free structures so producer and consumer indices never share
// a line (false sharing would serialise the two threads). Header only, any thread.
#pragma once

#include <cstddef>

namespace cdpr::runtime {

// std::hardware_destructive_interference_size is 64 on x86-64 but GCC warns that it is ABI
// unstable (-Winterference-size); a fixed 64 is what every target of this project uses.
inline constexpr std::size_t kCacheLine_bytes = 64;

}  // namespace cdpr::runtime
