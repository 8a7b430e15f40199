// The profile-scanning head in simulation: a line laser whose light plane cuts a solid, seen by a
// camera inclined to that plane, rendered with the exact truth of the trace (the analytic
// intersection of the plane and the solid, projected through the camera) and of the solid.
// Also a chessboard laid in the laser plane (exact area coverage) for the plane calibration.
//
// Frames: the laser plane is z = 0 of the plane frame (x, y in mm). The object's axis is the
// plane's normal; the object frame has z_O along the axis (0..length) and its section at z_O = s
// lies in the laser plane when the view's section offset is s. A view turns the object by its
// angle about the axis, which passes through `axis_mm` of the plane frame. The camera and the
// laser source are on the plane's -y side, the camera above the plane (z > 0). Pixel centres are
// integer coordinates (OpenCV's convention). Pure functions; any thread.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"

namespace cdpr::sim {

/// The head's camera: a pinhole (no distortion) looking at the laser plane.
struct ScanCamera {
  int width = 752;
  int height = 582;
  double pixel_w_mm = 0.0086;
  double pixel_h_mm = 0.0083;
  double focal_mm = 15.0;
  double distance_mm = 122.0;       ///< camera centre to the look-at point (magnification ~0.14)
  double inclination_deg = 45.0;    ///< optical axis to the laser plane
  Eigen::Vector2d look_at_mm{0.0, -12.0};  ///< where the optical axis meets the plane

  double fx() const { return focal_mm / pixel_w_mm; }
  double fy() const { return focal_mm / pixel_h_mm; }
  double cx() const { return 0.5 * (width - 1); }
  double cy() const { return 0.5 * (height - 1); }
  /// Camera centre in the plane frame.
  Eigen::Vector3d centre() const;
  /// Rows: the camera's x, y, z axes in the plane frame (x_cam = R (X - C)).
  Eigen::Matrix3d rotation() const;
  /// Plane-frame point -> pixel; false when behind the camera.
  bool project(const Eigen::Vector3d& p, Eigen::Vector2d& px) const;
  /// Pixel -> the point of the laser plane (z = 0) it sees, plane frame mm.
  Eigen::Vector2d pixel_to_plane(const Eigen::Vector2d& px) const;
  /// The exact image-to-plane homography (pixels -> plane mm), for tests.
  Eigen::Matrix3d plane_homography() const;
};

/// The solids the renderer knows: their sections are dense closed polylines (counter-clockwise,
/// chords <= 0.02 mm, so the polygon is the true outline to < 1e-4 mm).
struct ScanSolid {
  enum class Kind { cylinder, connector };
  Kind kind = Kind::cylinder;
  double radius_mm = 21.5;  ///< cylinder
  double length_mm = 24.0;
  // Connector: a rounded rectangle with two rounded and two chamfered corners, a key notch in
  // its top side, and a step (the section inset) from step_z_mm on along the axis.
  double width_mm = 30.0;
  double height_mm = 18.0;
  double corner_radius_mm = 2.5;
  double chamfer_mm = 2.0;
  double notch_width_mm = 5.0;
  double notch_depth_mm = 2.0;
  double step_z_mm = 16.5;
  double step_inset_mm = 1.5;

  /// The section at axial position z_mm (object frame, mm), counter-clockwise.
  std::vector<Eigen::Vector2d> section(double z_mm) const;
  /// The corner points of the section (object frame), for the corner checks; none for a cylinder.
  std::vector<Eigen::Vector2d> corners(double z_mm) const;
  /// The solid's exact volume, mm^3 (the polygon's, which is the outline's to < 1e-6 relative).
  double volume_mm3() const;
};

/// Light, sensor and surface effects of a scan frame.
struct ScanEffects {
  double line_waist_mm = 0.25;   ///< laser sheet 1/e^2 half-thickness at the object
  double peak_dn = 200.0;        ///< line peak on a white surface facing both camera and laser
  double albedo = 1.0;           ///< surface reflectance (a dark object: < 0.3)
  double ambient_dn = 6.0;       ///< uniform ambient light
  double ambient_gradient_dn = 0.0;  ///< extra ambient rising linearly across the image
  double read_noise_dn = 0.0;    ///< sensor noise sigma
  double speckle = 0.0;          ///< speckle contrast (std of the multiplicative grain)
  double speckle_grain_px = 1.2; ///< speckle grain size (Gaussian correlation sigma)
  double blur_px = 0.0;          ///< lens blur sigma
  double specular_dn = 0.0;      ///< a glint on the trace: its peak, DN (saturates when large)
  double specular_radius_px = 4.0;
  int supersample = 2;           ///< rays per pixel per axis (a box filter; the line is >= 2 px wide)
};

/// One image of the plan: section offset (mm along the axis) and view angle (deg).
struct ScanView {
  double offset_mm = 0.0;
  double angle_deg = 0.0;
};

/// The whole scene of a scan: camera, solid, where the axis crosses the plane, laser source.
struct ScanScene {
  ScanCamera camera;
  ScanSolid solid;
  ScanEffects effects;
  Eigen::Vector2d axis_mm{0.0, 0.0};        ///< axis through the laser plane, plane frame
  Eigen::Vector2d laser_source_mm{0.0, -160.0};  ///< the laser's fan origin in the plane
};

/// A point of the true trace: where the plane meets the solid's surface, lit and seen.
struct ScanTruthPoint {
  Eigen::Vector2d px;        ///< image position
  Eigen::Vector2d plane_mm;  ///< plane frame
  Eigen::Vector2d object_mm; ///< object frame (the section's coordinates)
};

/// A rendered frame: 8-bit grey pixels and the truth.
struct ScanFrame {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> gray;      ///< row-major, stride = width
  std::vector<ScanTruthPoint> trace;   ///< visible, lit points along the outline (in order)
  std::vector<std::vector<ScanTruthPoint>> runs;  ///< `trace` split where visibility breaks
};

/// Renders one view of the laser trace; `seed` drives the noise and the speckle.
Result<ScanFrame> render_scan(const ScanScene& scene, const ScanView& view, std::uint64_t seed);

/// A chessboard laid in the laser plane: inner corners cols x rows, square size, the plane-frame
/// position of inner corner (0, 0) and the board's rotation in the plane.
struct PlaneBoard {
  int cols = 13;
  int rows = 9;
  double square_mm = 2.5;
  Eigen::Vector2d origin_mm{-15.0, -22.0};
  double angle_deg = 0.0;
  /// Board coordinates (mm, inner corner (0,0) at the origin) -> plane frame.
  Eigen::Vector2d to_plane(const Eigen::Vector2d& board_mm) const;
};

/// Renders the board under even light (exact coverage per pixel) with the scene's noise and blur.
Result<ScanFrame> render_plane_board(const ScanCamera& camera, const PlaneBoard& board, const ScanEffects& effects,
                                     std::uint64_t seed);

}  // namespace cdpr::sim
