#include "cdpr/vision/detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "blobs.hpp"
#include "classify.hpp"
#include "cdpr/vision/scale_method.hpp"
#include "plane_map.hpp"
#include "refine.hpp"
#include "signal.hpp"

namespace cdpr::vision {

using namespace detail;

namespace {

constexpr int kMaxFixedLandmarks = 16;
constexpr int kGapCells = 2;  // bridges dark cables up to ~8 px wide
// Largest RMS of the fixed landmarks' corners about their plane map (their configured layout);
// a good detection is at 0.02-0.2 px.
constexpr double kMaxLayoutRmsPx = 1.0;

enum class Mode { Scale, Similarity, Homography, Pose };

std::string_view mode_name(Mode m) {
  switch (m) {
    case Mode::Scale: return "scale";
    case Mode::Similarity: return "similarity";
    case Mode::Homography: return "homography";
    case Mode::Pose: return "pose";
  }
  return "?";
}

double max_corner_shift(const std::array<Point2, 4>& a, const std::array<Point2, 4>& b) {
  double m = 0;
  for (std::size_t k = 0; k < 4; ++k) m = std::max(m, std::hypot(a[k].x - b[k].x, a[k].y - b[k].y));
  return m;
}

std::array<Point2, 4> world_corners(Point2 c, double size) {
  const double h = size / 2;
  return {Point2{c.x - h, c.y - h}, Point2{c.x + h, c.y - h}, Point2{c.x + h, c.y + h}, Point2{c.x - h, c.y + h}};
}

// The per-frame check of a kept fixed landmark: along each side, kCheckColumns short profiles
// across the edge (bilinear, 1 px apart, starting from the kept corners), and per profile the
// area of the normalised signal q = (e - out) / (in - out) over the edge window, with the side's
// levels (medians over its profiles, so a cable across a few of them does not move them). An
// edge that moves outward by d px adds d to that area (exactly, for an edge whose blur fits in
// the window), whatever the light: a uniform gain or offset cancels in q. Compared with the
// areas of the frame the fit came from, half a side at a time (median over its profiles: a
// rotation moves the halves apart, a crossing cable spoils only a few).
constexpr int kCheckColumns = 16;
using EdgeAreas = std::array<double, 4 * kCheckColumns>;

template <class Signal>
bool edge_areas(const Signal& sig, const std::array<Point2, 4>& q, double window_px, EdgeAreas& area) {
  constexpr double kMinCheckContrast = 20.0;  // excess red units, as the edge locator's
  const int hw = static_cast<int>(std::ceil(window_px));
  const double level_d = hw + 2.0;
  std::array<double, kCheckColumns> in, out, in_s, out_s;
  for (std::size_t k = 0; k < 4; ++k) {
    const Point2 a = q[k], b = q[(k + 1) % 4];
    const double L = std::hypot(b.x - a.x, b.y - a.y);
    if (!(L > 8 * level_d)) return false;
    const double ux = (b.x - a.x) / L, uy = (b.y - a.y) / L, nx = uy, ny = -ux;  // outward
    // Away from the corners, where the other side's edge enters the profile.
    const double t0 = level_d + 2, span = L - 2 * t0;
    for (int j = 0; j < kCheckColumns; ++j) {
      const double t = t0 + span * (j + 0.5) / kCheckColumns;
      const double bx = a.x + ux * t, by = a.y + uy * t;
      double e_in, e_out;
      if (!sig.sample(bx - nx * level_d, by - ny * level_d, e_in) || !sig.sample(bx + nx * level_d, by + ny * level_d, e_out)) {
        return false;
      }
      double sum = 0;  // the profile between the two level points: inside the signal's box
      for (int d = -hw; d <= hw; ++d) sum += sig.at(bx + nx * d, by + ny * d);
      in[static_cast<std::size_t>(j)] = e_in;
      out[static_cast<std::size_t>(j)] = e_out;
      area[k * kCheckColumns + static_cast<std::size_t>(j)] = sum;
    }
    in_s = in;
    out_s = out;
    auto mid = [](std::array<double, kCheckColumns>& v) {
      std::nth_element(v.begin(), v.begin() + kCheckColumns / 2, v.end());
      return v[kCheckColumns / 2];
    };
    const double lin = mid(in_s), lout = mid(out_s), c = lin - lout;
    if (!(std::abs(c) > kMinCheckContrast)) return false;
    for (std::size_t j = 0; j < kCheckColumns; ++j) {
      double& v = area[k * kCheckColumns + j];
      v = (v - (2 * hw + 1) * lout) / c;
    }
  }
  return true;
}

// Largest shift, px, of any half side between two sets of edge areas (median over its profiles).
double max_edge_shift(const EdgeAreas& now, const EdgeAreas& ref) {
  constexpr std::size_t kHalf = kCheckColumns / 2;
  double m = 0;
  std::array<double, kHalf> dv;
  for (std::size_t h = 0; h < 4 * kCheckColumns; h += kHalf) {
    for (std::size_t j = 0; j < kHalf; ++j) dv[j] = now[h + j] - ref[h + j];
    std::nth_element(dv.begin(), dv.begin() + kHalf / 2, dv.end());
    m = std::max(m, std::abs(dv[kHalf / 2]));
  }
  return m;
}

}  // namespace

struct LandmarkDetector::Impl {
  VisionConfig cfg;
  std::optional<CameraIntrinsics> cam;
  Mode mode = Mode::Similarity;
  BlobFinder blobs;
  std::vector<Blob> blob_list;
  std::vector<SquareFit> cands;
  RefineScratch scratch;
  Assignment assign;
  DetectionResult result;
  char msg[512] = {};

  // Tracking: the last quadrilateral (image px) per slot (fixed landmarks, then the effector).
  std::vector<std::array<Point2, 4>> track_quad;
  std::vector<Point2> track_velocity;
  std::vector<SquareFit> track_fit;
  bool tracking_valid = false;

  // Fixed landmarks in tracking mode: they do not move in a fixed camera's frames, so their last
  // full fit is kept and only checked per frame (edge_areas on the excess red from the kept
  // corners, compared with the same check on the frame the fit came from: both start from the
  // same quadrilateral, so the comparison has no bias between signals or passes). A side that
  // moved by more than vision.fixed_moved_px (camera bumped), or a fit older than
  // vision.fixed_refit_frames frames, is refitted as before.
  std::vector<SquareFit> fixed_kept;
  std::vector<EdgeAreas> fixed_ref;
  std::vector<int> fixed_age;        // frames since the kept fit (staggered, may start negative)
  std::vector<char> fixed_ref_ok;    // the reference check succeeded
  long fixed_refits = 0;

  // Mode scale on YCbCr input: the starting method works on BGR.
  cv::Mat ycrcb, bgr, cb_up, cr_up;

  const CameraIntrinsics* camp() const { return cam ? &*cam : nullptr; }

  void begin() {
    result.ok = false;
    result.error.clear();
    result.mode = mode_name(mode);
    result.tracked = false;
    result.full_frame_needed = false;
    result.landmarks.clear();
    result.has_effector = false;
    result.scale_px_per_mm = 0;
  }

  // A frame of another size (a camera reopened at another size, a refused frame in between):
  // the tracked positions belong to the old frames, so the next frame is searched whole.
  void size_seen(int w, int h) {
    if (w != seen_w || h != seen_h) tracking_valid = false;
    seen_w = w;
    seen_h = h;
  }

  void set_error(const char* fmt, const char* arg = "") {
    std::snprintf(msg, sizeof msg, fmt, arg);
    result.error.assign(msg);
    result.ok = false;
  }

  bool accept(const SquareFit& f) const {
    return f.side_ratio <= 1 + cfg.square_tolerance && f.side_px >= cfg.min_landmark_px &&
           f.side_px <= cfg.max_landmark_px && f.inliers >= f.samples / 2;
  }

  // Chroma (excess red) first: it always steps at a landmark's edge; then, if configured, the
  // full-resolution luma merged in side by side (JPEG 4:2:0 chroma alone is coarse).
  template <class Signal, class Luma>
  bool refine(const Signal& sig, const Luma& luma, const std::array<Point2, 4>& coarse, SquareFit& f,
              bool fine_only = false) {
    SquareFit first;
    // Full frame: every chroma column or row (2 px on 4:2:0 planes, 1 px on BGR).
    const double chroma_step = fine_only ? kChromaTrackStepPx : 1.0 / std::min(sig.gsx(), sig.gsy());
    // One side without a clean excess-red edge (material or a shadow right beyond it) may still be
    // measured on the chroma that nulls that material or on luma; if neither does, the square
    // is not measured (never a position from the blob's side).
    if (!refine_square(sig, coarse, cfg.edge_window_px, camp(), scratch, first, fine_only, chroma_step, true)) {
      f = first;  // the reason it failed
      return false;
    }
    const bool rescued = first.unmeasured_side >= 0;
    relocate_reddish_sides(sig, cfg.edge_window_px, camp(), scratch, first, chroma_step);
    if (!cfg.refine_luma) {
      f = first;
    } else {
      refine_merge(luma, first, cfg.edge_window_px, camp(), scratch, f, kLumaStepPx, sig.gsx() < 1 || sig.gsy() < 1);
    }
    if (f.unmeasured_side >= 0) return false;  // failed_side etc. say why
    if (rescued && !(rescue_is_square(f, first.failed_side) && paper_inside_sides(sig, f))) return false;
    if (square_model) choose_square_sides(f, square_sx, square_sy, square_pp, camp());
    if (square_model) constrain_to_square(f, square_sx, square_sy, square_pp, camp());
    return true;
  }

  // A side measured on another signal than excess red may have found another edge beside the
  // landmark's (a strip's far edge 1-2 px out). Only where the landmark is seen as a square
  // (fronto-parallel modes) is there a check independent of that side: its distance to the
  // opposite side (the mean length of the two sides between them, square pixels) equals the
  // other pair's within kRescueSquarePx. Elsewhere (a tilted camera's perspective) the square
  // stays unmeasured.
  static constexpr double kRescueSquarePx = 0.6;
  bool rescue_is_square(const SquareFit& f, int side) const {
    if (!square_model || side < 0 || side > 3) return false;
    auto len = [&](std::size_t k) {
      const Point2 a = f.corners_ideal[k], b = f.corners_ideal[(k + 1) % 4];
      return std::hypot(square_sx * (b.x - a.x), square_sy * (b.y - a.y));
    };
    const std::size_t k = static_cast<std::size_t>(side);
    const double across = 0.5 * (len((k + 1) % 4) + len((k + 3) % 4)), along = 0.5 * (len(k) + len((k + 2) % 4));
    return std::abs(across - along) <= kRescueSquarePx;
  }

  // Spacing of the fine pass's profiles along a side, px. Full frame: chroma at every sample of
  // its plane (every 2 px on 4:2:0; every px on BGR, where full-resolution chroma is the better
  // signal, see refine_merge). Tracking: every 3 px; on JPEG chroma the line gets weight 1
  // against luma's 8 where luma steps, so sparse chroma profiles cost no accuracy on data/frames
  // (every 2, 2.5, 3 or 4 px: all within the bounds, corner RMS within ~0.01 px of every px).
  // Luma stays at every px: sparser luma is not robust there (every 1.5, 2 and 4 px break the
  // dim/noisy bounds; 3 px passes by chance).
  static constexpr double kChromaTrackStepPx = 3.0, kLumaStepPx = 1.0;
  // Fronto-parallel measurement modes see every landmark as a square (see constrain_to_square).
  bool square_model = false;
  double square_sx = 1, square_sy = 1;
  Point2 square_pp{0, 0};

  template <class Signal>
  bool check_fixed(const Signal& sig, const SquareFit& kept, EdgeAreas& areas) const {
    return edge_areas(sig, kept.corners_px, cfg.edge_window_px, areas);
  }

  // Keeps track_fit[i] (a fresh full fit of fixed landmark i) and its reference check.
  template <class Signal>
  void keep_fixed(const Signal& sig, std::size_t i, int age) {
    fixed_kept[i] = track_fit[i];
    fixed_ref_ok[i] = check_fixed(sig, fixed_kept[i], fixed_ref[i]) ? 1 : 0;
    fixed_age[i] = age;
  }

  template <class Signal, class Luma, class Build>
  void run(const Signal& sig, const Luma& luma, int width, int height, Build build) {
    if (cfg.tracking && tracking_valid && track(sig, luma, width, height, build)) {
      result.tracked = true;
    } else if (windows_only) {
      // A partial frame: the full-frame search would read what was not decoded.
      tracking_valid = false;
      result.full_frame_needed = true;
      set_error("tracking lost: the whole frame is needed");
      return;
    } else if (!full_frame(sig, luma, width, height, build)) {
      tracking_valid = false;
      return;
    }
    measure();
  }

  template <class Signal, class Luma, class Build>
  bool full_frame(const Signal& sig, const Luma& luma, int width, int height, Build build) {
    const CellRect all{0, 0, width / kCellPx, height / kCellPx};
    const double min_cells = 0.5 * (cfg.min_landmark_px / kCellPx) * (cfg.min_landmark_px / kCellPx);
    cands.clear();
    retries = 0;
    if (!build(all) || !blobs.label(static_cast<int>(min_cells), kGapCells, blob_list)) {
      set_error("the frame is too noisy to label (too many red regions)");
      return false;
    }
    unmeasured = 0;
    for (const Blob& b : blob_list) {
      if (b.side_px < 0.7 * cfg.min_landmark_px || b.side_px > 1.3 * cfg.max_landmark_px) continue;
      if (!square_blob(b) || !refine_candidate(sig, luma, b)) retry_redder(sig, luma, b, build);
    }
    classify(cands, cfg, assign);
    const std::size_t nf = cfg.fixed_landmarks.size();
    track_fit.resize(nf + 1);
    for (std::size_t i = 0; i < nf; ++i) {
      if (assign.fixed[i] < 0) {
        if (cands.empty()) {
          set_error("no red landmark found");
        } else {
          set_error("fixed landmark %s not found", cfg.fixed_landmarks[i].name.c_str());
        }
        append_unmeasured();
        report_found();
        return false;
      }
      track_fit[i] = cands[static_cast<std::size_t>(assign.fixed[i])];
    }
    if (assign.effector < 0) {
      report_found();
      set_error("effector landmark not found");
      append_unmeasured();
      return false;
    }
    track_fit[nf] = cands[static_cast<std::size_t>(assign.effector)];
    for (std::size_t i = 0; i <= nf; ++i) track_velocity[i] = {0, 0};
    if (cfg.tracking) {
      // Staggered ages: the periodic refits of different landmarks fall on different frames.
      const int every = cfg.fixed_refit_frames;
      for (std::size_t i = 0; i < nf; ++i) {
        keep_fixed(sig, i, -static_cast<int>(static_cast<long>(i) * every / static_cast<long>(nf)));
      }
    }
    return true;
  }

  static bool square_blob(const Blob& b) { return b.fill >= 0.75 && b.fill <= 1.3 && b.side_ratio <= 1.6; }

  // Refines a square blob into a candidate; false (and the reason noted) if it cannot be measured.
  template <class Signal, class Luma>
  bool refine_candidate(const Signal& sig, const Luma& luma, const Blob& b) {
    SquareFit f;
    if (!refine(sig, luma, b.corners_px, f)) {
      note_unmeasured(b, f);
      return false;
    }
    if (accept(f) && cands.size() < 64) cands.push_back(f);
    return true;
  }

  // Reddish surroundings (wood, orange, pink: excess red 40-90 against the paper's ~110) next to a
  // landmark join its blob at the configured threshold, and the joined shape is no square or
  // cannot be refined. Such a blob is split again at 75 % of its own reddest excess red (its 90th
  // percentile, sampled on a 16 x 16 grid over its box), which keeps the paper and drops what is
  // merely reddish; every square found there is refined as usual.
  template <class Signal, class Luma, class Build>
  void retry_redder(const Signal& sig, const Luma& luma, const Blob& b, Build build) {
    // Long bars and sparse clutter hold no landmark-sized square; the count bounds the work.
    if (retries >= kMaxRetries || b.side_ratio > 3.0 || b.fill < 0.3) return;
    ++retries;
    std::array<double, 256> v;
    std::size_t m = 0;
    const double x0 = b.x0 * kCellPx, y0 = b.y0 * kCellPx, x1 = (b.x1 + 1) * kCellPx - 1, y1 = (b.y1 + 1) * kCellPx - 1;
    for (int j = 0; j < 16; ++j) {
      for (int i = 0; i < 16; ++i) {
        double e;
        if (sig.sample(x0 + (x1 - x0) * (i + 0.5) / 16, y0 + (y1 - y0) * (j + 0.5) / 16, e)) v[m++] = e;
      }
    }
    if (m < 16) return;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m * 9 / 10), v.begin() + static_cast<std::ptrdiff_t>(m));
    const int t = static_cast<int>(0.75 * v[m * 9 / 10]);
    if (t <= cfg.excess_red_threshold + 5) return;  // nothing redder to split off
    const CellRect r{b.x0, b.y0, b.x1 - b.x0 + 1, b.y1 - b.y0 + 1};
    const double min_cells = 0.5 * (cfg.min_landmark_px / kCellPx) * (cfg.min_landmark_px / kCellPx);
    blobs.set_threshold(t);
    const bool ok = build(r) && blobs.label(static_cast<int>(min_cells), kGapCells, retry_list);
    blobs.set_threshold(cfg.excess_red_threshold);
    if (!ok) return;
    for (const Blob& rb : retry_list) {
      if (rb.side_px < 0.7 * cfg.min_landmark_px || rb.side_px > 1.3 * cfg.max_landmark_px || !square_blob(rb)) continue;
      refine_candidate(sig, luma, rb);
    }
  }
  static constexpr int kMaxRetries = 32;
  int retries = 0;
  std::vector<Blob> retry_list;

  // Red squares whose sides could not be measured (kept for the error message: the landmark a
  // user misses is most likely one of them, and the reason says what to look at).
  static constexpr int kMaxUnmeasured = 2;
  struct Unmeasured {
    Point2 center_px;
    int side = -1, kept = 0, profiles = 0;
  };
  std::array<Unmeasured, kMaxUnmeasured> unmeasured_list{};
  int unmeasured = 0;

  void note_unmeasured(const Blob& b, const SquareFit& f) {
    if (unmeasured >= kMaxUnmeasured) return;
    Point2 c{0, 0};
    for (const auto& p : b.corners_px) c = {c.x + p.x / 4, c.y + p.y / 4};
    unmeasured_list[static_cast<std::size_t>(unmeasured++)] = {c, f.failed_side, f.failed_kept, f.failed_profiles};
  }

  // "...: a red square at (x, y) px could not be measured: its bottom side kept 3 of 40 edge
  // profiles (needs 8)", for each square noted (fixed-size buffer: no allocation).
  void append_unmeasured() {
    static constexpr const char* kSide[4] = {"top", "right", "bottom", "left"};
    std::size_t len = std::strlen(msg);
    for (int i = 0; i < unmeasured && len + 1 < sizeof msg; ++i) {
      const Unmeasured& u = unmeasured_list[static_cast<std::size_t>(i)];
      const char* side = u.side >= 0 && u.side < 4 ? kSide[u.side] : "a";
      int w;
      if (u.profiles > 0) {
        w = std::snprintf(msg + len, sizeof msg - len,
                          "; a red square at (%.0f, %.0f) px could not be measured: its %s side kept %d of %d edge "
                          "profiles (needs 8)", u.center_px.x, u.center_px.y, side, u.kept, u.profiles);
      } else {
        w = std::snprintf(msg + len, sizeof msg - len,
                          "; a red square at (%.0f, %.0f) px could not be measured: its %s side has no clean edge "
                          "within the image", u.center_px.x, u.center_px.y, side);
      }
      if (w < 0) break;
      len = std::min(sizeof msg - 1, len + static_cast<std::size_t>(w));
    }
    result.error.assign(msg);
  }

  // Fixed landmarks found so far are still reported when the frame fails.
  void report_found() {
    for (std::size_t i = 0; i < cfg.fixed_landmarks.size(); ++i) {
      if (assign.fixed[i] >= 0) push_landmark(i, cands[static_cast<std::size_t>(assign.fixed[i])], 0);
    }
  }

  template <class Signal, class Luma, class Build>
  bool track(const Signal& sig, const Luma& luma, int width, int height, Build build) {
    const std::size_t nf = cfg.fixed_landmarks.size(), n = nf + 1;
    for (std::size_t i = 0; i < n; ++i) {
      if (i < nf && fixed_ref_ok[i] && ++fixed_age[i] < cfg.fixed_refit_frames) {
        EdgeAreas now;
        if (check_fixed(sig, fixed_kept[i], now) && max_edge_shift(now, fixed_ref[i]) <= cfg.fixed_moved_px) {
          track_fit[i] = fixed_kept[i];
          continue;
        }
      }
      if (i < nf) ++fixed_refits;
      std::array<Point2, 4> q = track_quad[i];
      double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
      for (auto& p : q) {
        p.x += track_velocity[i].x;
        p.y += track_velocity[i].y;
        x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
      }
      const double last_side = track_fit[i].side_px;
      // Fast path: the predicted corners are usually within a pixel or two, so only the fine pass
      // is needed; it must land where predicted, else the window search below takes over.
      {
        SquareFit f;
        if (refine(sig, luma, q, f, true) && accept(f) && std::abs(f.side_px - last_side) <= 0.05 * last_side &&
            max_corner_shift(f.corners_px, q) < 2.0) {
          const Point2 before = track_fit[i].center_px;
          track_velocity[i] = i + 1 == n ? Point2{f.center_px.x - before.x, f.center_px.y - before.y} : Point2{0, 0};
          track_fit[i] = f;
          if (i < nf) keep_fixed(sig, i, 0);
          continue;
        }
      }
      const double m = cfg.tracking_margin_px;
      const int cx0 = std::max(0, static_cast<int>((x0 - m) / kCellPx));
      const int cy0 = std::max(0, static_cast<int>((y0 - m) / kCellPx));
      const int cx1 = std::min(width / kCellPx, static_cast<int>((x1 + m) / kCellPx) + 1);
      const int cy1 = std::min(height / kCellPx, static_cast<int>((y1 + m) / kCellPx) + 1);
      const CellRect r{cx0, cy0, cx1 - cx0, cy1 - cy0};
      const double min_cells = 0.5 * (last_side / kCellPx) * (last_side / kCellPx);
      if (!build(r) || !blobs.label(static_cast<int>(min_cells), kGapCells, blob_list)) return false;
      const Blob* best = nullptr;
      for (const Blob& b : blob_list) {
        if (std::abs(b.side_px - last_side) > 0.3 * last_side + kCellPx) continue;
        if (b.fill < 0.75 || b.fill > 1.3 || b.side_ratio > 1.6) continue;
        if (!best || b.area_cells > best->area_cells) best = &b;
      }
      if (!best) return false;
      SquareFit f;
      if (!refine(sig, luma, best->corners_px, f)) return false;
      if (!accept(f) || std::abs(f.side_px - last_side) > 0.15 * last_side) return false;
      const Point2 before = track_fit[i].center_px;
      track_velocity[i] = i + 1 == n ? Point2{f.center_px.x - before.x, f.center_px.y - before.y} : Point2{0, 0};
      track_fit[i] = f;
      if (i < nf) keep_fixed(sig, i, 0);
    }
    return true;
  }

  void push_landmark(std::size_t slot, const SquareFit& f, double scale) {
    LandmarkResult l;
    const bool fixed = slot < cfg.fixed_landmarks.size();
    l.name = fixed ? std::string_view(cfg.fixed_landmarks[slot].name) : std::string_view("effector");
    l.size_mm = fixed ? cfg.fixed_landmarks[slot].size_mm : cfg.effector_size_mm;
    l.fixed = fixed;
    l.corners_px = f.corners_px;
    l.center_px = f.center_px;
    l.side_px = f.side_px;
    l.measured_size_mm = scale > 0 ? f.side_px / scale : 0;
    l.edge_sigma_px = f.edge_sigma_px;
    l.profiles_per_side = f.side_profiles;
    l.edge_rms_px = f.side_rms_px;
    l.luma_profiles_per_side = f.luma_profiles;
    result.landmarks.push_back(l);
  }

  // The effector's 1-sigma per image axis, px.
  Point2 effector_sigma_px(const SquareFit& e, const PlaneMap& map, std::size_t nf) const {
    // 1-sigma: the effector centre from its four lines, plus the plane map's translation and
    // scale/rotation uncertainty from its corner residuals, carried to the effector's distance.
    const double sx = 0.5 * std::hypot(e.line_sigma_px[1], e.line_sigma_px[3]);
    const double sy = 0.5 * std::hypot(e.line_sigma_px[0], e.line_sigma_px[2]);
    const double dof = std::max(1, 2 * map.n - map.params);
    const double s_corner = std::max(map.rms_px * std::sqrt(2.0 * map.n / dof), 0.02);
    // The fixed landmarks' centres from their own lines, as the effector's: with two fixed
    // landmarks the map has as many parameters as their centres have coordinates, so its corner
    // residuals do not show an error of a centre at all (a side pushed out by its surroundings
    // moves its landmark's centre by half that). The mean of the nf centres bounds the map's
    // translation error from below.
    double v_fix = 0;
    for (std::size_t i = 0; i < nf; ++i) {
      for (const double ls : track_fit[i].line_sigma_px) v_fix += 0.125 * ls * ls;
    }
    const double s_fix = std::sqrt(v_fix) / static_cast<double>(nf);
    const double s_t = std::max(s_corner / std::sqrt(static_cast<double>(map.n)), s_fix);
    const double d = std::hypot(e.center_ideal.x - map.centroid_px.x, e.center_ideal.y - map.centroid_px.y);
    const double s_rot = s_t * d / map.spread_px;
    return {std::sqrt(sx * sx + s_t * s_t + s_rot * s_rot), std::sqrt(sy * sy + s_t * s_t + s_rot * s_rot)};
  }

  // The fronto-parallel pose is a similarity only in square pixels: rescale the ideal image
  // to the mean focal length (a webcam's fx and fy differ by a few 0.1 %, i.e. ~1 mm here).
  void to_square_pixels(std::size_t nf) {
    const double f = 0.5 * (cam->fx + cam->fy);
    auto sq = [&](Point2& p) {
      p = {cam->cx + f * (p.x - cam->cx) / cam->fx, cam->cy + f * (p.y - cam->cy) / cam->fy};
    };
    for (std::size_t i = 0; i <= nf; ++i) {
      for (auto& p : track_fit[i].corners_ideal) sq(p);
      sq(track_fit[i].center_ideal);
    }
  }

  // The plane map from the fixed landmarks' corners; false (with the error set) if the fit fails
  // or the landmarks do not fit their configured layout.
  bool fit_plane_map(std::size_t nf, PlaneMap& map) {
    Correspondences c;
    for (std::size_t i = 0; i < nf; ++i) {
      const auto& fl = cfg.fixed_landmarks[i];
      const auto w = world_corners({fl.center_mm.x(), fl.center_mm.y()}, fl.size_mm);
      for (std::size_t k = 0; k < 4; ++k) c.add(w[k], track_fit[i].corners_ideal[k]);
    }
    bool ok = false;
    switch (mode) {
      case Mode::Similarity: ok = fit_similarity(c, map); break;
      case Mode::Homography: ok = fit_homography(c, map); break;
      case Mode::Pose: ok = fit_pose(c, *cam, nf >= 4, map); break;
      case Mode::Scale: break;
    }
    if (!ok) {
      set_error("the plane fit failed (degenerate landmark layout)");
      tracking_valid = false;
      return false;
    }
    // The fixed landmarks' corners must fit their configured layout to a fraction of a pixel; a
    // landmark merged with something red beside it, or moved on the frame, does not: then no
    // position is better than a wrong one.
    if (map.rms_px > kMaxLayoutRmsPx) {
      std::snprintf(msg, sizeof msg,
                    "the fixed landmarks do not fit their configured layout (corner RMS %.2f px, at most %.2f): one is "
                    "mis-measured or has moved", map.rms_px, kMaxLayoutRmsPx);
      result.error.assign(msg);
      result.ok = false;
      tracking_valid = false;
      return false;
    }
    return true;
  }

  // Measured sizes: the mean side through the plane map (each landmark in its own plane; the
  // effector's at offset z).
  void report_sizes(std::size_t nf, const PlaneMap& map, double z) {
    for (std::size_t i = 0; i <= nf; ++i) {
      const SquareFit& f = track_fit[i];
      const double zz = i == nf ? z : 0.0;
      double side = 0;
      for (std::size_t k = 0; k < 4; ++k) {
        const Point2 a = map.to_world(f.corners_ideal[k], zz), b = map.to_world(f.corners_ideal[(k + 1) % 4], zz);
        side += std::hypot(b.x - a.x, b.y - a.y) / 4;
      }
      result.landmarks[i].measured_size_mm = side;
    }
  }

  void measure() {
    const std::size_t nf = cfg.fixed_landmarks.size();
    if (mode == Mode::Pose && nf < 4) to_square_pixels(nf);
    PlaneMap map;
    if (!fit_plane_map(nf, map)) return;
    const SquareFit& e = track_fit[nf];
    const double z = cfg.effector_plane_offset_mm;
    if (mode == Mode::Similarity && z != 0) {
      // No intrinsics: the camera distance follows from the effector's apparent magnification
      // against the fixed landmarks' scale, m = D / (D + z); principal point at the image centre.
      const double m = e.side_px / cfg.effector_size_mm / map.scale_px_per_mm;
      if (m > 1.0001 || m < 0.9999) map.distance_mm = std::abs(z * m / (1 - m));
      map.principal_px = {0.5 * (frame_w - 1), 0.5 * (frame_h - 1)};
    }
    const Point2 pos = map.to_world(e.center_ideal, z);
    // Local scale at the effector (its plane), for sizes and sigma.
    const Point2 pdx = map.to_world({e.center_ideal.x + 1, e.center_ideal.y}, z);
    const Point2 pdy = map.to_world({e.center_ideal.x, e.center_ideal.y + 1}, z);
    const double mm_per_px = 0.5 * (std::hypot(pdx.x - pos.x, pdx.y - pos.y) + std::hypot(pdy.x - pos.x, pdy.y - pos.y));
    for (std::size_t i = 0; i < nf; ++i) push_landmark(i, track_fit[i], 0);
    push_landmark(nf, e, 0);
    report_sizes(nf, map, z);
    const Point2 sigma_px = effector_sigma_px(e, map, nf);
    result.scale_px_per_mm = map.scale_px_per_mm;
    result.has_effector = true;
    result.effector.center_px = e.center_px;
    result.effector.position_mm = pos;
    result.effector.sigma_mm = {sigma_px.x * mm_per_px, sigma_px.y * mm_per_px};
    result.ok = pos.x == pos.x && pos.y == pos.y;
    if (!result.ok) set_error("the effector position is not finite");
    for (std::size_t i = 0; i <= nf; ++i) track_quad[i] = track_fit[i].corners_px;
    tracking_valid = result.ok;
  }

  int frame_w = 0, frame_h = 0;
  int seen_w = 0, seen_h = 0;  ///< size of the last frame given, measured or not
  bool windows_only = false;   ///< detect_windows(): the frame is valid inside the windows only
};

Result<LandmarkDetector> LandmarkDetector::create(const VisionConfig& cfg, std::optional<CameraIntrinsics> intrinsics) {
  auto impl = std::make_unique<Impl>();
  impl->cfg = cfg;
  impl->cam = intrinsics;
  const std::size_t nf = cfg.fixed_landmarks.size();
  if (nf == 0) return fail("vision: at least one fixed landmark is needed");
  if (nf > kMaxFixedLandmarks) return fail("vision: at most 16 fixed landmarks are supported");
  const std::string& m = cfg.measurement;
  if (m == "scale") {
    impl->mode = Mode::Scale;
  } else if (m == "similarity") {
    if (nf < 2) return fail("vision.measurement similarity needs two fixed landmarks");
    impl->mode = Mode::Similarity;
  } else if (m == "homography") {
    if (nf < 4) return fail("vision.measurement homography needs four fixed landmarks");
    impl->mode = Mode::Homography;
  } else if (m == "pose") {
    if (!intrinsics) return fail("vision.measurement pose needs camera.intrinsics_file");
    if (nf < 2) return fail("vision.measurement pose needs two fixed landmarks");
    impl->mode = Mode::Pose;
  } else if (m == "auto") {
    impl->mode = nf < 2 ? Mode::Scale : intrinsics ? Mode::Pose : nf >= 4 ? Mode::Homography : Mode::Similarity;
  } else {
    return fail("vision.measurement: unknown mode '" + m + "'");
  }
  if (impl->mode == Mode::Similarity || (impl->mode == Mode::Pose && nf < 4)) {
    impl->square_model = true;
    if (intrinsics && impl->mode == Mode::Pose) {
      // Square pixels: the same rescaling to the mean focal length as measure() applies.
      const double f = 0.5 * (intrinsics->fx + intrinsics->fy);
      impl->square_sx = f / intrinsics->fx;
      impl->square_sy = f / intrinsics->fy;
      impl->square_pp = {intrinsics->cx, intrinsics->cy};
    }
  }
  impl->blobs.set_threshold(cfg.excess_red_threshold);
  impl->result.landmarks.reserve(nf + 1);
  impl->result.error.reserve(512);
  impl->cands.reserve(64);
  impl->blob_list.reserve(1024);
  impl->retry_list.reserve(64);
  impl->assign.fixed.reserve(nf);
  impl->track_quad.resize(nf + 1);
  impl->track_velocity.resize(nf + 1);
  impl->track_fit.resize(nf + 1);
  impl->fixed_kept.resize(nf);
  impl->fixed_ref.resize(nf);
  impl->fixed_age.assign(nf, 0);
  impl->fixed_ref_ok.assign(nf, 0);
  impl->scratch.reserve(4096);
  return LandmarkDetector(std::move(impl));
}

LandmarkDetector::LandmarkDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LandmarkDetector::LandmarkDetector(LandmarkDetector&&) noexcept = default;
LandmarkDetector& LandmarkDetector::operator=(LandmarkDetector&&) noexcept = default;
LandmarkDetector::~LandmarkDetector() = default;

void LandmarkDetector::reset_tracking() { impl_->tracking_valid = false; }

int LandmarkDetector::tracking_windows(std::span<PixelRect> out) const {
  const Impl& d = *impl_;
  const std::size_t n = d.cfg.fixed_landmarks.size() + 1;
  if (!d.cfg.tracking || !d.tracking_valid || d.mode == Mode::Scale || out.size() < n) return 0;
  // What track() reads: the predicted quadrilateral (last corners plus velocity; the fixed
  // landmarks' kept fit is their last quadrilateral too), the window search's margin around it,
  // and beyond that the edge profiles' reach (refine: window + 7 px, levels, reddish sides 6 px).
  const double pad = d.cfg.tracking_margin_px + d.cfg.edge_window_px + 16.0;
  for (std::size_t i = 0; i < n; ++i) {
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (const Point2& p : d.track_quad[i]) {
      const double x = p.x + d.track_velocity[i].x, y = p.y + d.track_velocity[i].y;
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
    }
    PixelRect& r = out[i];
    r.x0 = std::clamp(static_cast<int>(std::floor(x0 - pad)), 0, d.seen_w);
    r.y0 = std::clamp(static_cast<int>(std::floor(y0 - pad)), 0, d.seen_h);
    r.x1 = std::clamp(static_cast<int>(std::ceil(x1 + pad)) + 1, 0, d.seen_w);
    r.y1 = std::clamp(static_cast<int>(std::ceil(y1 + pad)) + 1, 0, d.seen_h);
  }
  return static_cast<int>(n);
}

const DetectionResult& LandmarkDetector::detect_windows(const YCbCrView& frame) {
  impl_->windows_only = true;
  const DetectionResult& r = detect(frame);
  impl_->windows_only = false;
  return r;
}
long LandmarkDetector::fixed_refits() const { return impl_->fixed_refits; }
std::string_view LandmarkDetector::mode() const { return mode_name(impl_->mode); }

const DetectionResult& LandmarkDetector::detect(const YCbCrView& f) {
  Impl& d = *impl_;
  d.begin();
  d.size_seen(f.y.width, f.y.height);
  if (f.y.empty() || f.cr.empty() || f.cb.empty()) {
    d.set_error("empty frame (zero size or no data)");
    return d.result;
  }
  const bool sub_ok = (f.cr.width == f.y.width || f.cr.width == (f.y.width + 1) / 2) &&
                      (f.cr.height == f.y.height || f.cr.height == (f.y.height + 1) / 2) &&
                      f.cb.width == f.cr.width && f.cb.height == f.cr.height;
  if (!sub_ok || f.y.stride < f.y.width || f.cr.stride < f.cr.width || f.cb.stride < f.cb.width) {
    d.set_error("inconsistent YCbCr planes (sizes or strides)");
    return d.result;
  }
  if (f.y.width < 2 * kCellPx || f.y.height < 2 * kCellPx) {
    d.set_error("frame too small");
    return d.result;
  }
  d.frame_w = f.y.width;
  d.frame_h = f.y.height;
  if (d.mode == Mode::Scale) {
    // The starting method works on BGR: upsample chroma, convert (allocates; baseline only).
    const cv::Mat y(f.y.height, f.y.width, CV_8UC1, const_cast<std::uint8_t*>(f.y.data), static_cast<std::size_t>(f.y.stride));
    const cv::Mat cr(f.cr.height, f.cr.width, CV_8UC1, const_cast<std::uint8_t*>(f.cr.data), static_cast<std::size_t>(f.cr.stride));
    const cv::Mat cb(f.cb.height, f.cb.width, CV_8UC1, const_cast<std::uint8_t*>(f.cb.data), static_cast<std::size_t>(f.cb.stride));
    cv::resize(cr, d.cr_up, y.size(), 0, 0, cv::INTER_LINEAR);
    cv::resize(cb, d.cb_up, y.size(), 0, 0, cv::INTER_LINEAR);
    const cv::Mat planes[3] = {y, d.cr_up, d.cb_up};
    cv::merge(planes, 3, d.ycrcb);
    cv::cvtColor(d.ycrcb, d.bgr, cv::COLOR_YCrCb2BGR);
    detect_scale(BgrView{d.bgr.data, d.bgr.cols, d.bgr.rows, static_cast<std::ptrdiff_t>(d.bgr.step), 3}, d.cfg, d.result);
    return d.result;
  }
  const CrSignal cr{f.cr, chroma_per_luma(f.cr.width, f.y.width), chroma_per_luma(f.cr.height, f.y.height),
                   f.y.width, f.y.height, f.cb};
  const LumaSignal luma{f.y};
  d.run(cr, luma, f.y.width, f.y.height, [&](CellRect r) { return d.blobs.build_from_cr(f.cr, f.cb, f.y.width, f.y.height, r); });
  return d.result;
}

const DetectionResult& LandmarkDetector::detect_bgr(const BgrView& f) {
  Impl& d = *impl_;
  d.begin();
  d.size_seen(f.width, f.height);
  if (f.data == nullptr || f.width <= 0 || f.height <= 0) {
    d.set_error("empty frame (zero size or no data)");
    return d.result;
  }
  if (f.channels != 3) {
    std::snprintf(d.msg, sizeof d.msg, "expected a 3-channel BGR image, got %d channel(s)", f.channels);
    d.result.error.assign(d.msg);
    return d.result;
  }
  if (f.stride < 3 * static_cast<std::ptrdiff_t>(f.width)) {
    d.set_error("BGR stride is smaller than the row");
    return d.result;
  }
  if (f.width < 2 * kCellPx || f.height < 2 * kCellPx) {
    d.set_error("frame too small");
    return d.result;
  }
  d.frame_w = f.width;
  d.frame_h = f.height;
  if (d.mode == Mode::Scale) {
    detect_scale(f, d.cfg, d.result);
    return d.result;
  }
  const BgrSignal sig{f};
  const BgrLumaSignal luma{f};
  d.run(sig, luma, f.width, f.height, [&](CellRect r) { return d.blobs.build_from_bgr(f, r); });
  return d.result;
}

}  // namespace cdpr::vision
