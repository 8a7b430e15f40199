// Internal: sub-pixel square geometry. Along each side of a coarse quadrilateral, profiles of
// the unclipped excess-red signal are taken across the edge (along the signal's own pixel
// columns or rows for a side within 30 degrees of an axis, no interpolation; along the normal,
// bilinear, otherwise); each profile's edge position is
// its normalised area over a window re-centred on the edge (unbiased for any symmetric blur, and
// it averages noise without taking in the texture far from the edge), with
// the inside and outside levels fitted along the whole side (a straight trend: light gradients)
// rather than taken from each noisy profile; one
// line is fitted per side with Tukey weights (cables, specks and corners' neighbourhoods drop
// out); corners are the intersections of adjacent lines, the centre the diagonals' intersection.
// With intrinsics, edge points are undistorted before fitting (sides are straight only in the
// ideal image) and the corners are distorted back for reporting.
#pragma once

#include <array>
#include <vector>

#include "cdpr/vision/camera_intrinsics.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision::detail {

struct Line {
  double nx = 0, ny = 0, c = 0;  ///< nx x + ny y = c, unit normal
};

struct SquareFit {
  std::array<Point2, 4> corners_px;     ///< image (as seen, distorted) TL, TR, BR, BL
  std::array<Point2, 4> corners_ideal;  ///< undistorted pinhole pixels (= corners_px without a lens)
  Point2 center_px, center_ideal;
  std::array<Line, 4> lines;               ///< the sides in the ideal image (top, right, bottom, left)
  std::array<double, 4> line_sigma_px{};  ///< 1-sigma of each line's offset
  double edge_sigma_px = 0;               ///< robust spread of edge samples about their lines
  std::array<double, 4> contrast{};       ///< |inside - outside| level of each side, signal units
  std::array<double, 4> sharpness{};      ///< mean slope of the normalised edge, 1/px (blur and resolution)
  double side_px = 0;                     ///< mean side (ideal image)
  double side_ratio = 0;                  ///< longest / shortest side
  int inliers = 0, samples = 0;
  std::array<int, 4> side_profiles{};      ///< edge profiles kept per side by its line fit
  std::array<int, 4> side_sampled{};       ///< edge profiles sampled per side (kept or not)
  std::array<double, 4> side_rms_px{};     ///< RMS of those edge points about the side's line
  std::array<int, 4> luma_profiles{};      ///< the same for the luma refit merged in (0: none)
  /// The two measurements a merged side came from, where they disagree by more than
  /// kSideDisagreePx (see choose_square_sides): the excess-red line and the luma line.
  std::array<Line, 4> chroma_lines{}, luma_lines{};
  std::array<bool, 4> disagree{};
  /// Why a refinement failed: the side (top, right, bottom, left; -1 none), the profiles it kept
  /// and those it had (a side too short for its profiles: both 0).
  int failed_side = -1, failed_kept = 0, failed_profiles = 0;
  /// A side the signal could not measure while the other three were (refine_square with
  /// `tolerate_one_side`): its line is only the starting estimate, to be measured on another
  /// signal (relocate_reddish_sides, refine_merge) or the square reported unmeasurable; -1 none.
  int unmeasured_side = -1;
};

struct RefineScratch {
  std::vector<Point2> pts;
  std::vector<double> bw;  ///< base weight of each point in the line fit
  std::vector<double> res, tmp, w;
  std::vector<double> prof_t, prof_in, prof_out;  ///< per profile along one side
  std::vector<double> prof_bx, prof_by, prof_d0;  ///< its base point and first sample's distance
  std::vector<int> prof_k;                         ///< its sample count
  std::vector<int> prof_k2;                        ///< indices of accepted profiles
  std::vector<double> prof_d, lev_in, lev_out;     ///< local levels: edge and smoothed levels
  std::vector<double> prof_move;                   ///< how far the edge moved in its last round
  std::vector<double> prof_P;                      ///< the profiles' prefix sums
  std::vector<unsigned char> prof_ok;
  std::vector<double> prof;                        ///< the profiles' samples, one after another
  void reserve(std::size_t n);
};

/// Refines a coarse quadrilateral (TL, TR, BR, BL, image px). `window_px` is the half width of
/// the window, centred on the edge, whose area locates it (profiles reach 3 px further). False if a side has too few usable edge samples.
/// `fine_only`: the corners are already within ~2 px (tracking), skip the coarse pass.
/// `fine_step_px`: spacing of the fine pass's profiles along a side (sparser = faster; the line
/// fit averages fewer edge samples). `tolerate_one_side`: one side without a clean edge does not
/// fail the refinement; it keeps its starting line and is named in out.unmeasured_side (with the
/// failure's reason in failed_side/kept/profiles).
template <class Signal>
bool refine_square(const Signal& sig, const std::array<Point2, 4>& coarse, double window_px,
                   const CameraIntrinsics* cam, RefineScratch& scratch, SquareFit& out, bool fine_only = false,
                   double fine_step_px = 1.0, bool tolerate_one_side = false);

/// Sides with coloured material beyond them (orange, wood, pink; a green or blue board behind a
/// grey band: a second excess-red step right beyond the paper's) are located again on the chroma
/// signal normal to that side's material colour, on which it and grey are both zero (see
/// refine.cpp). `fit` is an excess-red refinement of `sig`; unchanged where nothing coloured
/// lies beyond a side or the paper would not stand out.
template <class Signal>
void relocate_reddish_sides(const Signal& sig, double window_px, const CameraIntrinsics* cam, RefineScratch& scratch,
                            SquareFit& fit, double step_px);

/// Whether the paper's signal, read kPaperInsidePx inside each side (median along its middle
/// 80 %), reaches a share of its level at the centre on every side: a side on the far edge of
/// reddish material beyond the landmark has that material inside it. For squares with a side
/// measured on another signal than excess red (see SquareFit::unmeasured_side).
template <class Signal>
bool paper_inside_sides(const Signal& sig, const SquareFit& fit);

/// Refines again on a second signal from `first`'s corners (e.g. full-resolution luma after
/// chroma) and merges the two line sets side by side: where luma steps clearly, weighted 8 : 1
/// for coarse chroma (`chroma_subsampled`, or a BGR image whose chroma edges are visibly softer
/// than luma's: a JPEG decode), less where the lines' noise outweighs their error floors, by
/// inverse variance for full-resolution chroma (see refine.cpp).
/// `out` = first when the second signal has no usable edges.
template <class Signal>
void refine_merge(const Signal& sig, const SquareFit& first, double window_px, const CameraIntrinsics* cam,
                  RefineScratch& scratch, SquareFit& out, double step_along_px, bool chroma_subsampled);

/// Intersection of two lines (false if parallel).
bool intersect(const Line& a, const Line& b, Point2& p);

/// Corners, centre and side statistics of `out` from four lines (ideal image).
bool finish_geometry(const std::array<Line, 4>& lines, const CameraIntrinsics* cam, SquareFit& out);

/// Fronto-parallel measurement (similarity, or pose with fewer than four fixed landmarks): the
/// image of a square is a square, so its four lines share one angle and one side length. Refits
/// the lines under that constraint (4 parameters instead of 8), weighted by each line's offset
/// variance, in square-pixel coordinates (ideal x scaled by `sx`, y by `sy` about `pp`). Noise
/// then averages over all four sides. Leaves `fit` unchanged if the result is degenerate.
void constrain_to_square(SquareFit& fit, double sx, double sy, Point2 pp, const CameraIntrinsics* cam);

/// Two signals that see one side's edge more than kSideDisagreePx apart: one of them was taken by
/// something beside the landmark (luma by a bar or shadow next to the edge, excess red by reddish
/// material), and their weighted mean is wrong for both. A fronto-parallel square has equal
/// sides, so of the combinations of each such side's two lines the one whose square is most
/// square (top-bottom against left-right separation, in square-pixel coordinates) is taken, when
/// it is squarer than the merged lines by more than the noise. Leaves `fit` unchanged otherwise.
void choose_square_sides(SquareFit& fit, double sx, double sy, Point2 pp, const CameraIntrinsics* cam);

/// A side's excess-red and luma lines this far apart (px, at the side's middle) disagree.
inline constexpr double kSideDisagreePx = 0.3;

}  // namespace cdpr::vision::detail
