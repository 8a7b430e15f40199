// MjpegDecoder::decode_windows: the MCU rows and columns under the tracking windows only.
//
// Cost (measured on a 1080p frame of the simulator, libjpeg-turbo 2.1): the entropy decoding of
// the rows up to the lowest window cannot be skipped (baseline JPEG has no index into its
// stream); jpeg_skip_scanlines does only that for the rows between windows (about 1 ms for the
// upper two thirds of the frame, of 3 ms for the whole decode). The IDCT, upsampling and the
// copy into planes of the decoded pixels cost about 3.5 times the entropy decoding per pixel.
// One crop per pass: windows side by side (the two upper pulleys) either share a pass over the
// columns between them or get a pass each, re-reading the entropy of the rows above; plan()
// picks the cheaper (on the simulator's frames: one pass each).
#include <algorithm>
#include <array>
#include <cstring>
#include <string>

#include "mjpeg_windows.hpp"

namespace cdpr::io {

namespace {

using Windows = detail::JpegWindowState;

void error_exit(j_common_ptr c) {
  auto* e = reinterpret_cast<Windows::Error*>(c->err);
  (*c->err->format_message)(c, e->text);
  std::longjmp(e->jump, 1);
}

void emit_message(j_common_ptr c, int level) {
  auto* e = reinterpret_cast<Windows::Error*>(c->err);
  if (level < 0 && !e->warned) {
    e->warned = true;
    (*c->err->format_message)(c, e->text);
  }
}

void output_message(j_common_ptr) {}  // never to stderr: the caller reports

constexpr int kMaxWindows = 32;

struct Band {
  int y0 = 0, y1 = 0;
};

/// One decompression: one column range, the row bands in it (sorted, disjoint).
struct Pass {
  int x0 = 0, x1 = 0;
  int bands = 0;
  std::array<Band, kMaxWindows> band{};
  int bottom() const { return band[static_cast<std::size_t>(bands - 1)].y1; }
  int rows() const {
    int n = 0;
    for (int i = 0; i < bands; ++i) n += band[static_cast<std::size_t>(i)].y1 - band[static_cast<std::size_t>(i)].y0;
    return n;
  }
};

/// The header facts a pass needs: size and the luma sampling (chroma is 1x1).
struct Header {
  int width = 0, height = 0;
  int h_samp = 1, v_samp = 1;
};

// Relative cost, in entropy-decoded pixels: a pass re-reads its header and tables, decodes the
// entropy of every row above its lowest band, and IDCTs and outputs its bands' columns.
constexpr double kDecodePerPixel = 3.5, kPassSetup = 40000;
double cost(const Pass& p, int width) {
  return kPassSetup + static_cast<double>(width) * p.bottom() + kDecodePerPixel * (p.x1 - p.x0) * p.rows();
}

Pass merged(const Pass& a, const Pass& b) {
  Pass m;
  m.x0 = std::min(a.x0, b.x0);
  m.x1 = std::max(a.x1, b.x1);
  std::array<Band, 2 * kMaxWindows> all{};
  int n = 0;
  for (int i = 0; i < a.bands; ++i) all[static_cast<std::size_t>(n++)] = a.band[static_cast<std::size_t>(i)];
  for (int i = 0; i < b.bands; ++i) all[static_cast<std::size_t>(n++)] = b.band[static_cast<std::size_t>(i)];
  std::sort(all.begin(), all.begin() + n, [](const Band& l, const Band& r) { return l.y0 < r.y0; });
  for (int i = 0; i < n; ++i) {
    const Band& x = all[static_cast<std::size_t>(i)];
    Band* last = m.bands > 0 ? &m.band[static_cast<std::size_t>(m.bands - 1)] : nullptr;
    if (last != nullptr && x.y0 <= last->y1) {
      last->y1 = std::max(last->y1, x.y1);
    } else {
      m.band[static_cast<std::size_t>(m.bands++)] = x;
    }
  }
  return m;
}

/// Windows aligned to whole MCUs, then merged greedily while a merge makes the whole cheaper.
int plan(std::span<const PixelRect> windows, const Header& h, std::array<Pass, kMaxWindows>& passes) {
  const int ax = 8 * h.h_samp, ay = 8 * h.v_samp;
  int n = 0;
  for (const PixelRect& w : windows) {
    if (n == kMaxWindows) break;
    Pass p;
    p.x0 = std::clamp(w.x0, 0, h.width) / ax * ax;
    p.x1 = std::min(h.width, (std::clamp(w.x1, 0, h.width) + ax - 1) / ax * ax);
    const int y0 = std::clamp(w.y0, 0, h.height) / ay * ay;
    const int y1 = std::min(h.height, (std::clamp(w.y1, 0, h.height) + ay - 1) / ay * ay);
    if (p.x1 <= p.x0 || y1 <= y0) continue;
    p.bands = 1;
    p.band[0] = {y0, y1};
    passes[static_cast<std::size_t>(n++)] = p;
  }
  for (bool again = true; again && n > 1;) {
    again = false;
    double best = 0;
    int bi = -1, bj = -1;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const Pass& a = passes[static_cast<std::size_t>(i)];
        const Pass& b = passes[static_cast<std::size_t>(j)];
        const double gain = cost(a, h.width) + cost(b, h.width) - cost(merged(a, b), h.width);
        if (gain > best) best = gain, bi = i, bj = j;
      }
    }
    if (bi >= 0) {
      passes[static_cast<std::size_t>(bi)] = merged(passes[static_cast<std::size_t>(bi)], passes[static_cast<std::size_t>(bj)]);
      passes[static_cast<std::size_t>(bj)] = passes[static_cast<std::size_t>(--n)];
      again = true;
    }
  }
  return n;
}

// Everything below runs between setjmp and a possible longjmp from libjpeg: plain data only,
// no object with a destructor in these frames.

bool read_window_header(Windows& w, std::span<const std::uint8_t> jpeg, Header& h) {
  jpeg_decompress_struct& c = w.cinfo;
  if (setjmp(w.err.jump)) {
    jpeg_abort_decompress(&c);
    return false;
  }
  jpeg_mem_src(&c, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&c, TRUE);
  const bool colour = c.num_components == 3 && c.jpeg_color_space == JCS_YCbCr && c.comp_info[1].h_samp_factor == 1 &&
                      c.comp_info[1].v_samp_factor == 1 && c.comp_info[2].h_samp_factor == 1 &&
                      c.comp_info[2].v_samp_factor == 1 && c.comp_info[0].h_samp_factor <= 2 &&
                      c.comp_info[0].v_samp_factor <= 2;
  h.width = static_cast<int>(c.image_width);
  h.height = static_cast<int>(c.image_height);
  h.h_samp = c.comp_info[0].h_samp_factor;
  h.v_samp = c.comp_info[0].v_samp_factor;
  jpeg_abort_decompress(&c);
  if (!colour) std::snprintf(w.err.text, sizeof w.err.text, "not a colour 4:2:0, 4:2:2, 4:4:0 or 4:4:4 JPEG");
  return colour && !w.err.warned;
}

/// Scanline `y` (interleaved YCbCr, the crop's columns from x0) into the planes.
void store_row(const JSAMPLE* src, int y, int x0, int width, const Header& h, const PlaneTargets& t) {
  std::uint8_t* yd = t.y + static_cast<std::ptrdiff_t>(y) * t.y_stride + x0;
  for (int i = 0; i < width; ++i) yd[i] = src[3 * i];
  if (y % h.v_samp != 0) return;
  const int cy = y / h.v_samp;
  std::uint8_t* cb = t.cb + static_cast<std::ptrdiff_t>(cy) * t.chroma_stride;
  std::uint8_t* cr = t.cr + static_cast<std::ptrdiff_t>(cy) * t.chroma_stride;
  // Replicated chroma: the first pixel of each sample's pair holds the sample itself.
  for (int cx = x0 / h.h_samp, end = (x0 + width - 1) / h.h_samp; cx <= end; ++cx) {
    const int i = 3 * (cx * h.h_samp - x0);
    cb[cx] = src[i + 1];
    cr[cx] = src[i + 2];
  }
}

bool run_pass(Windows& w, std::span<const std::uint8_t> jpeg, const Pass& p, const Header& h, const PlaneTargets& t) {
  jpeg_decompress_struct& c = w.cinfo;
  if (setjmp(w.err.jump)) {
    jpeg_abort_decompress(&c);
    return false;
  }
  jpeg_mem_src(&c, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&c, TRUE);
  c.out_color_space = JCS_YCbCr;
  c.do_fancy_upsampling = FALSE;  // replication: chroma samples come out exactly as coded
  c.dct_method = JDCT_ISLOW;      // the IDCT turbojpeg's whole-frame decode uses
  jpeg_start_decompress(&c);
  JDIMENSION x0 = static_cast<JDIMENSION>(p.x0), width = static_cast<JDIMENSION>(p.x1 - p.x0);
  jpeg_crop_scanline(&c, &x0, &width);
  const std::size_t row_bytes = 3u * width;
  JSAMPROW ptrs[16];
  const int per_read = std::min(16, static_cast<int>(w.rows.size() / row_bytes));
  for (int k = 0; k < per_read; ++k) ptrs[k] = w.rows.data() + static_cast<std::size_t>(k) * row_bytes;
  for (int b = 0; b < p.bands && !w.err.warned; ++b) {
    const Band& band = p.band[static_cast<std::size_t>(b)];
    if (static_cast<int>(c.output_scanline) < band.y0) {
      jpeg_skip_scanlines(&c, static_cast<JDIMENSION>(band.y0) - c.output_scanline);
    }
    while (static_cast<int>(c.output_scanline) < band.y1 && !w.err.warned) {
      const int y = static_cast<int>(c.output_scanline);
      const int got = static_cast<int>(jpeg_read_scanlines(&c, ptrs, static_cast<JDIMENSION>(per_read)));
      if (got <= 0) break;
      for (int k = 0; k < got; ++k) store_row(ptrs[k], y + k, static_cast<int>(x0), static_cast<int>(width), h, t);
    }
  }
  jpeg_abort_decompress(&c);
  return !w.err.warned;
}

}  // namespace

detail::JpegWindowState::JpegWindowState() {
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = error_exit;
  err.mgr.emit_message = emit_message;
  err.mgr.output_message = output_message;
  jpeg_create_decompress(&cinfo);
}

detail::JpegWindowState::~JpegWindowState() { jpeg_destroy_decompress(&cinfo); }

Result<void> MjpegDecoder::decode_windows(std::span<const std::uint8_t> jpeg, std::span<const PixelRect> windows,
                                          FrameBuffer& out) {
  if (jpeg.size() < 4 || jpeg.size() > 0x7fffffffu || jpeg[0] != 0xFF || jpeg[1] != 0xD8) {
    return fail("not a JPEG (no start-of-image marker)");
  }
  if (!windows_) windows_ = std::make_unique<detail::JpegWindowState>();
  Windows& w = *windows_;
  w.err.warned = false;
  Header h;
  if (!read_window_header(w, jpeg, h)) return fail(std::string("JPEG header: ") + w.err.text);
  const int cw = (h.width + h.h_samp - 1) / h.h_samp, ch = (h.height + h.v_samp - 1) / h.v_samp;
  if (!out.set_size(h.width, h.height, cw, ch)) {
    return fail("JPEG " + std::to_string(h.width) + "x" + std::to_string(h.height) + " does not fit the " +
                std::to_string(out.max_width_px()) + "x" + std::to_string(out.max_height_px()) + " frame buffers");
  }
  // Room for 16 scanlines of the widest crop: allocated with the first frame, then kept.
  const std::size_t need = 16u * 3u * static_cast<std::size_t>(h.width + 16 * h.h_samp);
  if (w.rows.size() < need) w.rows.resize(need);
  std::array<Pass, kMaxWindows> passes;
  const int n = plan(windows, h, passes);
  const PlaneTargets t{out.y_data(), out.cb_data(), out.cr_data(), out.y_stride(), out.chroma_stride()};
  for (int i = 0; i < n; ++i) {
    if (!run_pass(w, jpeg, passes[static_cast<std::size_t>(i)], h, t)) {
      return fail(std::string("corrupt or truncated JPEG: ") + w.err.text);
    }
  }
  return {};
}

}  // namespace cdpr::io
