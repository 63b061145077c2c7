#include "dem/triangle_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace dem {

namespace {

struct CellKey {
  std::int64_t i, j, k;
  bool operator==(const CellKey& o) const { return i == o.i && j == o.j && k == o.k; }
};

struct CellKeyHash {
  std::size_t operator()(const CellKey& c) const {
    // Large odd multipliers spread neighbouring cells over the table.
    std::uint64_t h = static_cast<std::uint64_t>(c.i) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(c.j) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(c.k) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 31));
  }
};

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// Cell index of one coordinate; cell size = tol, or the exact bit pattern when tol == 0.
std::int64_t quantise(double c, double tol) {
  if (tol == 0.0) {
    if (c == 0.0) c = 0.0;  // -0.0 and 0.0 weld
    std::int64_t bits;
    std::memcpy(&bits, &c, sizeof bits);
    return bits;
  }
  const double q = std::floor(c / tol);
  if (!(std::fabs(q) < 4.0e18))
    throw std::invalid_argument(
        "TriangleMesh::from_soup: weld tolerance too small for the "
        "coordinate range");
  return static_cast<std::int64_t>(q);
}

}  // namespace

Vec3 TriangleMesh::normal(std::size_t t) const {
  const Vec3 n = cross(vertex(t, 1) - vertex(t, 0), vertex(t, 2) - vertex(t, 0));
  const double l = norm(n);
  return l > 0.0 ? n / l : Vec3{};
}

double TriangleMesh::area(std::size_t t) const {
  return 0.5 * norm(cross(vertex(t, 1) - vertex(t, 0), vertex(t, 2) - vertex(t, 0)));
}

TriangleMesh TriangleMesh::from_soup(const std::vector<std::array<Vec3, 3>>& soup,
                                     double weld_tolerance,
                                     std::vector<std::size_t>* degenerate) {
  if (!(weld_tolerance >= 0.0) || !std::isfinite(weld_tolerance))
    throw std::invalid_argument("TriangleMesh::from_soup: weld tolerance must be finite and >= 0");
  if (soup.size() > (kNone - 1) / 3)
    throw std::invalid_argument("TriangleMesh::from_soup: too many triangles");

  TriangleMesh mesh;
  const double tol = weld_tolerance;
  const double tol2 = tol * tol;
  const std::int64_t reach = tol > 0.0 ? 1 : 0;  // neighbouring cells to search

  // Representatives per cell, chained through next[].
  std::unordered_map<CellKey, std::uint32_t, CellKeyHash> head;
  head.reserve(soup.size() * 2);
  std::vector<std::uint32_t> next;
  next.reserve(soup.size() * 2);
  mesh.vertices.reserve(soup.size() * 2);

  auto weld = [&](const Vec3& p) -> std::uint32_t {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::invalid_argument("TriangleMesh::from_soup: non-finite vertex coordinate");
    const CellKey c{quantise(p.x, tol), quantise(p.y, tol), quantise(p.z, tol)};
    std::uint32_t best = kNone;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::int64_t di = -reach; di <= reach; ++di)
      for (std::int64_t dj = -reach; dj <= reach; ++dj)
        for (std::int64_t dk = -reach; dk <= reach; ++dk) {
          const auto it = head.find({c.i + di, c.j + dj, c.k + dk});
          if (it == head.end()) continue;
          for (std::uint32_t v = it->second; v != kNone; v = next[v]) {
            const double d2 = norm2(mesh.vertices[v] - p);
            if (d2 <= tol2 && d2 < best_d2) {
              best = v;
              best_d2 = d2;
            }
          }
        }
    if (best != kNone) return best;
    const auto v = static_cast<std::uint32_t>(mesh.vertices.size());
    mesh.vertices.push_back(p);
    auto [it, inserted] = head.try_emplace(c, v);
    next.push_back(inserted ? kNone : it->second);
    it->second = v;
    return v;
  };

  mesh.triangles.reserve(soup.size());
  for (std::size_t k = 0; k < soup.size(); ++k) {
    const auto& tri = soup[k];
    const std::array<std::uint32_t, 3> t{weld(tri[0]), weld(tri[1]), weld(tri[2])};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      if (degenerate) degenerate->push_back(k);
      continue;
    }
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3& b = mesh.vertices[t[1]];
    const Vec3& c = mesh.vertices[t[2]];
    // Zero area: |cross| below round-off relative to the longest edge squared.
    const double l2 = std::max({norm2(b - a), norm2(c - b), norm2(a - c)});
    if (norm(cross(b - a, c - a)) <= 1e-12 * l2) {
      if (degenerate) degenerate->push_back(k);
      continue;
    }
    mesh.triangles.push_back(t);
  }

  // Drop vertices used only by dropped triangles, keeping first-use order.
  std::vector<std::uint32_t> remap(mesh.vertices.size(), kNone);
  std::vector<Vec3> used;
  used.reserve(mesh.vertices.size());
  for (auto& t : mesh.triangles)
    for (auto& v : t) {
      if (remap[v] == kNone) {
        remap[v] = static_cast<std::uint32_t>(used.size());
        used.push_back(mesh.vertices[v]);
      }
      v = remap[v];
    }
  mesh.vertices = std::move(used);
  return mesh;
}

void TriangleMesh::translate(const Vec3& d) {
  for (auto& v : vertices) v += d;
}

void TriangleMesh::scale(double s) {
  for (auto& v : vertices) v *= s;
}

}  // namespace dem
