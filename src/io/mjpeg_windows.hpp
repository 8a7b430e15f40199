// libjpeg's decompressor behind MjpegDecoder::decode_windows (mjpeg_windows.cpp): the turbojpeg
// API decodes whole frames only; cropping and skipping need the libjpeg API.
// Threads: owned by one MjpegDecoder.
#pragma once

#include <csetjmp>
#include <cstddef>
#include <cstdio>
#include <vector>

#include <jpeglib.h>

#include "cdpr/io/mjpeg_decoder.hpp"

namespace cdpr::io {

namespace detail {

struct JpegWindowState {
  /// libjpeg reports errors by calling error_exit, which must not return: it jumps back to the
  /// pass that failed. Warnings (corrupt data libjpeg would pad with grey) are errors here too.
  struct Error {
    jpeg_error_mgr mgr{};
    std::jmp_buf jump{};
    bool warned = false;
    char text[JMSG_LENGTH_MAX] = {};
  };
  JpegWindowState();
  ~JpegWindowState();
  JpegWindowState(const JpegWindowState&) = delete;
  JpegWindowState& operator=(const JpegWindowState&) = delete;

  jpeg_decompress_struct cinfo{};
  Error err;
  std::vector<JSAMPLE> rows;  ///< interleaved YCbCr scanlines of one read, grown once
};

}  // namespace detail

}  // namespace cdpr::io
