// Atomic file replacement, the one way result files (calibrations, samples, camera intrinsics)
// are written: a temporary file in the same folder, fsync, rename, fsync of the folder. Blocking
// I/O: edge code, the CLI and the daemon's worker thread, never a real-time loop. Any thread.
#pragma once

#include <string>

#include "cdpr/core/result.hpp"

namespace cdpr {

/// Replaces `path` with `contents` atomically. On any failure the old file is left untouched
/// and the error names the path and the step that failed.
Result<void> write_file_atomically(const std::string& path, const std::string& contents);

/// The directory part of a path ("." if none).
std::string directory_of(const std::string& path);

}  // namespace cdpr
