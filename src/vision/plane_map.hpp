// Internal: the map between the landmark plane (world mm) and the ideal image (undistorted px),
// estimated from the fixed landmarks' corners, and back-projection of image points to a plane
// z = const (the effector's plane may be offset toward the camera). Fixed-size Eigen only.
#pragma once

#include <array>

#include <Eigen/Core>

#include "cdpr/vision/camera_intrinsics.hpp"
#include "cdpr/vision/detection.hpp"

namespace cdpr::vision::detail {

inline constexpr int kMaxCorrespondences = 64;

struct Correspondences {
  std::array<Point2, kMaxCorrespondences> world_mm;
  std::array<Point2, kMaxCorrespondences> image_px;  ///< ideal pixels
  int n = 0;
  void add(Point2 w, Point2 i) {
    if (n < kMaxCorrespondences) {
      world_mm[static_cast<std::size_t>(n)] = w;
      image_px[static_cast<std::size_t>(n)] = i;
      ++n;
    }
  }
};

enum class MapKind { Similarity, Homography, Pose };

struct PlaneMap {
  MapKind kind = MapKind::Similarity;
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();  ///< world (x, y, 1) -> image, z = 0 plane
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< pose: world -> camera
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  const CameraIntrinsics* cam = nullptr;
  /// Similarity with a plane offset: distance from the camera to the plane (mm) and the
  /// principal point; 0 = unknown (offset ignored).
  double distance_mm = 0;
  Point2 principal_px;
  double rms_px = 0;       ///< corner residual RMS of the fit
  double spread_px = 1;    ///< RMS distance of the fitted corners from their centroid
  Point2 centroid_px;
  int n = 0, params = 4;
  double scale_px_per_mm = 0;

  Point2 to_image(Point2 world_mm) const;
  /// Ideal image point -> world (x, y) on the plane z = z_mm.
  Point2 to_world(Point2 ideal_px, double z_mm) const;
};

bool fit_similarity(const Correspondences& c, PlaneMap& m);
bool fit_homography(const Correspondences& c, PlaneMap& m);
/// Needs m.cam; from a homography on >= 4 landmarks (full pose), else a fronto-parallel pose.
bool fit_pose(const Correspondences& c, const CameraIntrinsics& cam, bool full, PlaneMap& m);

}  // namespace cdpr::vision::detail
