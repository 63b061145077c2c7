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
  // Degenerate (zero-area) triangles are dropped.
  static TriangleMesh from_soup(const std::vector<std::array<Vec3, 3>>& soup,
                                double weld_tolerance);

  void translate(const Vec3& d);
  void scale(double s);
};

// Reads an ASCII or binary STL file (format detected from content). Coordinates are
// multiplied by `scale` (e.g. 1e-3 for files in mm). Throws InputError naming the file and
// the line (ASCII) or triangle (binary) on a missing, malformed or truncated file.
TriangleMesh read_stl(const std::string& path, double scale = 1.0,
                      double weld_tolerance_relative = 1e-9);

// Writes a binary STL (used for previews and tests).
void write_stl_binary(const std::string& path, const TriangleMesh& mesh,
                      const std::string& header = "dem triangle mesh");

}  // namespace dem
