// The solid from its stacked sections: each section's profile resampled to the same number of
// points (from the same direction about its centroid, evenly along its length), consecutive
// rings joined by quads, the first and last profiles extended by half a pitch and closed by
// ear-clipped caps; a closed, consistently oriented triangle mesh. Binary STL and PLY writers,
// an STL reader (vertices welded by their exact coordinates) and the checks: watertightness
// and the enclosed volume. Pure; any thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"

namespace cdpr::scan {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< counter-clockwise seen from outside
};

/// One section to stack: its offset along the axis and its closed counter-clockwise profile.
struct StackSection {
  double offset_mm = 0;
  std::vector<Eigen::Vector2d> profile;
};

/// The closed mesh of the sections (sorted by offset; >= 1, with distinct offsets). A single
/// section is extruded by `single_pitch_mm`.
Result<Mesh> stack_mesh(const std::vector<StackSection>& sections, int ring_points = 720, double single_pitch_mm = 1.0);

/// The axial span the mesh covers: [first - pitch/2, last + pitch/2].
std::array<double, 2> stack_span(const std::vector<StackSection>& sections, double single_pitch_mm = 1.0);

/// A profile resampled to `n` points evenly along its length, starting where the ray from its
/// centroid straight down (-y) leaves it.
std::vector<Eigen::Vector2d> resample_ring(const std::vector<Eigen::Vector2d>& profile, int n);

/// Triangles of a simple counter-clockwise polygon (ear clipping), counter-clockwise.
std::vector<std::array<std::uint32_t, 3>> triangulate_polygon(const std::vector<Eigen::Vector2d>& p);

struct MeshCheck {
  std::size_t boundary_edges = 0;      ///< directed edges without their reverse
  std::size_t non_manifold_edges = 0;  ///< directed edges used more than once
  std::size_t degenerate_triangles = 0;
  bool watertight() const { return boundary_edges == 0 && non_manifold_edges == 0 && degenerate_triangles == 0; }
};

MeshCheck check_mesh(const Mesh& m);
/// Enclosed volume (divergence theorem; positive for an outward-oriented closed mesh), mm^3.
double mesh_volume(const Mesh& m);

std::string format_stl_binary(const Mesh& m, const std::string& header = "cdpr scan reconstruct");
std::string format_ply_binary(const Mesh& m);
/// Reads a binary STL; vertices with identical coordinates become one.
Result<Mesh> parse_stl_binary(const std::string& bytes);

}  // namespace cdpr::scan
