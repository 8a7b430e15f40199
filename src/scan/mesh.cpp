#include "cdpr/scan/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numbers>

#include <Eigen/Geometry>

#include "cdpr/scan/profile.hpp"

namespace cdpr::scan {

namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;
using Tri = std::array<std::uint32_t, 3>;

double cross(const V2& a, const V2& b, const V2& c) { return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x(); }

bool in_triangle(const V2& p, const V2& a, const V2& b, const V2& c) {
  return cross(a, b, p) >= 0 && cross(b, c, p) >= 0 && cross(c, a, p) >= 0;
}

template <class T>
void put(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}

template <class T>
T get(const std::string& s, std::size_t at) {
  T v;
  std::memcpy(&v, s.data() + at, sizeof(T));
  return v;
}

}  // namespace

std::vector<Eigen::Vector2d> resample_ring(const std::vector<Eigen::Vector2d>& p, int n) {
  const std::size_t k = p.size();
  const V2 c = polygon_centroid(p);
  // The start: the edge crossed by the downward ray from the centroid (the lowest such crossing).
  std::size_t start = 0;
  double start_u = 0, lowest = 1e300;
  for (std::size_t i = 0; i < k; ++i) {
    const V2 a = p[i], b = p[(i + 1) % k];
    if ((a.x() - c.x()) * (b.x() - c.x()) > 0 || a.x() == b.x()) continue;
    const double u = (c.x() - a.x()) / (b.x() - a.x());
    const double y = a.y() + u * (b.y() - a.y());
    if (y < c.y() && y < lowest) {
      lowest = y;
      start = i;
      start_u = u;
    }
  }
  std::vector<V2> q;  // the polygon from the start point round
  q.push_back(p[start] + start_u * (p[(start + 1) % k] - p[start]));
  for (std::size_t j = 1; j <= k; ++j) q.push_back(p[(start + j) % k]);
  q.push_back(q.front());
  std::vector<double> s(q.size(), 0.0);
  for (std::size_t i = 1; i < q.size(); ++i) s[i] = s[i - 1] + (q[i] - q[i - 1]).norm();
  std::vector<V2> out;
  std::size_t e = 0;
  for (int i = 0; i < n; ++i) {
    const double at = s.back() * i / n;
    while (e + 2 < s.size() && s[e + 1] < at) ++e;
    const double len = s[e + 1] - s[e];
    out.push_back(len > 0 ? V2(q[e] + (at - s[e]) / len * (q[e + 1] - q[e])) : q[e]);
  }
  return out;
}

std::vector<std::array<std::uint32_t, 3>> triangulate_polygon(const std::vector<Eigen::Vector2d>& p) {
  const std::size_t n = p.size();
  std::vector<Tri> tris;
  if (n < 3) return tris;
  std::vector<std::size_t> prev(n), next(n);
  for (std::size_t i = 0; i < n; ++i) {
    prev[i] = (i + n - 1) % n;
    next[i] = (i + 1) % n;
  }
  auto is_ear = [&](std::size_t i) {
    const V2 &a = p[prev[i]], &b = p[i], &c = p[next[i]];
    if (cross(a, b, c) <= 0) return false;
    for (std::size_t j = next[next[i]]; j != prev[i]; j = next[j]) {
      if (cross(p[prev[j]], p[j], p[next[j]]) <= 0 && in_triangle(p[j], a, b, c)) return false;  // a reflex vertex inside
    }
    return true;
  };
  std::size_t left = n, i = 0, tries = 0;
  while (left > 3) {
    if (is_ear(i) || tries > left) {  // no ear in a whole round (collinear noise): clip anyway
      tris.push_back({static_cast<std::uint32_t>(prev[i]), static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(next[i])});
      next[prev[i]] = next[i];
      prev[next[i]] = prev[i];
      i = prev[i];
      --left;
      tries = 0;
    } else {
      i = next[i];
      ++tries;
    }
  }
  tris.push_back({static_cast<std::uint32_t>(prev[i]), static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(next[i])});
  return tris;
}

std::array<double, 2> stack_span(const std::vector<StackSection>& s, double single_pitch_mm) {
  if (s.empty()) return {0, 0};
  const double lo = s.size() > 1 ? s[1].offset_mm - s[0].offset_mm : single_pitch_mm;
  const double hi = s.size() > 1 ? s.back().offset_mm - s[s.size() - 2].offset_mm : single_pitch_mm;
  return {s.front().offset_mm - 0.5 * lo, s.back().offset_mm + 0.5 * hi};
}

Result<Mesh> stack_mesh(const std::vector<StackSection>& sections, int ring_points, double single_pitch_mm) {
  if (sections.empty()) return fail("no sections to stack");
  if (ring_points < 3) return fail("a ring needs >= 3 points");
  for (std::size_t k = 0; k < sections.size(); ++k) {
    if (sections[k].profile.size() < 3) return fail("section " + std::to_string(k) + " has no profile");
    if (k > 0 && !(sections[k].offset_mm > sections[k - 1].offset_mm)) return fail("sections must have increasing offsets");
  }
  const auto span = stack_span(sections, single_pitch_mm);
  std::vector<std::pair<double, std::vector<V2>>> rings;
  for (const auto& s : sections) rings.emplace_back(s.offset_mm, resample_ring(s.profile, ring_points));
  rings.insert(rings.begin(), {span[0], rings.front().second});
  rings.emplace_back(span[1], rings.back().second);
  Mesh m;
  const auto n = static_cast<std::uint32_t>(ring_points);
  for (const auto& [z, ring] : rings) {
    for (const V2& p : ring) m.vertices.emplace_back(p.x(), p.y(), z);
  }
  for (std::uint32_t r = 0; r + 1 < rings.size(); ++r) {
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t a = r * n + i, b = r * n + (i + 1) % n, c = b + n, d = a + n;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  }
  const auto cap = triangulate_polygon(rings.front().second);
  const std::uint32_t top = static_cast<std::uint32_t>(rings.size() - 1) * n;
  for (const Tri& t : cap) {
    m.triangles.push_back({t[0], t[2], t[1]});  // the bottom faces down
    m.triangles.push_back({top + t[0], top + t[1], top + t[2]});
  }
  return m;
}

MeshCheck check_mesh(const Mesh& m) {
  MeshCheck c;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const Tri& t : m.triangles) {
    const V3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &cc = m.vertices[t[2]];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(cc - a).norm() == 0.0) ++c.degenerate_triangles;
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  }
  for (const auto& [e, count] : edges) {
    if (count > 1) ++c.non_manifold_edges;
    if (!edges.contains({e.second, e.first})) ++c.boundary_edges;
  }
  return c;
}

double mesh_volume(const Mesh& m) {
  double v = 0;
  for (const Tri& t : m.triangles) v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]]));
  return v / 6.0;
}

std::string format_stl_binary(const Mesh& m, const std::string& header) {
  std::string s(80, ' ');
  std::copy_n(header.begin(), std::min<std::size_t>(header.size(), 80), s.begin());
  put(s, static_cast<std::uint32_t>(m.triangles.size()));
  for (const Tri& t : m.triangles) {
    const V3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    const V3 nrm = (b - a).cross(c - a).normalized();
    for (const V3& v : {nrm, a, b, c}) {
      for (int k = 0; k < 3; ++k) put(s, static_cast<float>(v[k]));
    }
    put(s, std::uint16_t{0});
  }
  return s;
}

std::string format_ply_binary(const Mesh& m) {
  std::string s = "ply\nformat binary_little_endian 1.0\ncomment cdpr scan reconstruct, mm\nelement vertex " +
                  std::to_string(m.vertices.size()) + "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                  std::to_string(m.triangles.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const V3& v : m.vertices) {
    for (int k = 0; k < 3; ++k) put(s, static_cast<float>(v[k]));
  }
  for (const Tri& t : m.triangles) {
    put(s, std::uint8_t{3});
    for (std::uint32_t i : t) put(s, static_cast<std::int32_t>(i));
  }
  return s;
}

Result<Mesh> parse_stl_binary(const std::string& bytes) {
  if (bytes.size() < 84) return fail("STL: shorter than its header");
  const auto n = get<std::uint32_t>(bytes, 80);
  if (bytes.size() != 84 + 50ull * n) return fail("STL: size does not match its " + std::to_string(n) + " triangles");
  Mesh m;
  std::map<std::array<float, 3>, std::uint32_t> ids;
  for (std::uint32_t t = 0; t < n; ++t) {
    Tri tri{};
    for (int v = 0; v < 3; ++v) {
      std::array<float, 3> p{};
      for (int k = 0; k < 3; ++k) p[static_cast<std::size_t>(k)] = get<float>(bytes, 84 + 50ull * t + 12 + 12ull * v + 4ull * k);
      const auto [it, fresh] = ids.emplace(p, static_cast<std::uint32_t>(m.vertices.size()));
      if (fresh) m.vertices.emplace_back(p[0], p[1], p[2]);
      tri[static_cast<std::size_t>(v)] = it->second;
    }
    m.triangles.push_back(tri);
  }
  return m;
}

}  // namespace cdpr::scan
