// JPEG files for tools (`cdpr camera grab`): a camera's MJPEG frame made a complete JPEG file,
// and the daemon's YCbCr planes written as a JPEG. Not on any real-time path (they allocate).
// Threads: any.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "cdpr/core/image.hpp"
#include "cdpr/core/result.hpp"

namespace cdpr::io {

/// True when the JPEG header (before its first scan) holds Huffman tables (DHT).
bool jpeg_has_huffman_tables(std::span<const std::uint8_t> jpeg);

/// `jpeg` as a complete JPEG file: unchanged when it has its Huffman tables, else with the
/// standard ones (ITU T.81 K.3) inserted before the first scan. UVC webcams leave them out
/// of MJPEG frames (the USB video class says the standard tables apply); many image readers
/// refuse such files. Lossless: the entropy-coded data is untouched. An error when `jpeg` is
/// not a JPEG or its header is cut short.
Result<std::vector<std::uint8_t>> with_huffman_tables(std::span<const std::uint8_t> jpeg);

/// The planes encoded as a baseline JPEG at `quality` (1-100), keeping their chroma
/// subsampling (4:2:0, 4:2:2 or 4:4:4 as the plane sizes say).
Result<std::vector<std::uint8_t>> encode_jpeg_planes(const YCbCrView& planes, int quality);

}  // namespace cdpr::io
