#pragma once
// Triangle surface with shared (welded) vertices, so that edges and vertices shared by
// neighbouring triangles are known topologically.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dem/vec3.h"

namespace dem {

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  std::size_t n_triangles() const { return triangles.size(); }
  Vec3 vertex(std::size_t t, int k) const { return vertices[triangles[t][k]]; }
  // Unit normal (v1-v0) x (v2-v0) / |...| of triangle t.
  Vec3 normal(std::size_t t) const;
  double area(std::size_t t) const;

  // Builds a mesh from independent triangles, merging vertices closer than weld_tolerance.
  // Degenerate (zero-area) triangles are dropped; their 0-based indices in the soup are
  // appended to *degenerate when it is given (file readers report them).
  static TriangleMesh from_soup(const std::vector<std::array<Vec3, 3>>& soup,
                                double weld_tolerance,
                                std::vector<std::size_t>* degenerate = nullptr);

  void translate(const Vec3& d);
  void scale(double s);
};

}  // namespace dem
