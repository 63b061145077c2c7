// Shear box geometry: ring volume and closure, rib spacing and heights, sawtooth profile,
// projected plate areas, the fixed-ball layer, placement and bad input.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "dem/constants.h"
#include "lab/box_geometry.h"
#include "dem/errors.h"
#include "dem/triangle_mesh.h"
#include "io/stl.h"
#include "tests/support/temp_dir.h"

using namespace dem;
namespace fs = std::filesystem;

namespace {


// Box of the dissertation, Ch. 3: 63.5 mm diameter; ring wall thickness chosen for the test.
constexpr double kRi = 31.75e-3;
constexpr double kRo = 41.75e-3;
constexpr double kHalfHeight = 15.875e-3;

using Edge = std::pair<std::uint32_t, std::uint32_t>;

// Number of times each directed edge occurs.
std::map<Edge, int> directed_edges(const TriangleMesh& m) {
  std::map<Edge, int> e;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++e[{t[k], t[(k + 1) % 3]}];
  return e;
}

// Number of triangles on each undirected edge.
std::map<Edge, int> undirected_edges(const TriangleMesh& m) {
  std::map<Edge, int> e;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      const auto a = t[k], b = t[(k + 1) % 3];
      ++e[{std::min(a, b), std::max(a, b)}];
    }
  return e;
}

// Divergence theorem: V = sum over triangles of (centroid . n) A / 3.
double enclosed_volume(const TriangleMesh& m) {
  double v = 0.0;
  for (std::size_t t = 0; t < m.n_triangles(); ++t) {
    const Vec3 c = (m.vertex(t, 0) + m.vertex(t, 1) + m.vertex(t, 2)) / 3.0;
    v += dot(c, m.normal(t)) * m.area(t) / 3.0;
  }
  return v;
}

double radius_xy(const Vec3& v) {
  return std::hypot(v.x, v.y);
}

// Signed distance in xy from the boundary of the disc polygon (n-gon inscribed in radius r,
// a vertex on +x): zero on its edges, negative inside.
double polygon_gap(const Vec3& v, double r, int n) {
  double d = -1e300;
  for (int k = 0; k < n; ++k) {
    const double a = (2 * k + 1) * kPi / n;  // outward normal of edge k
    d = std::max(d, v.x * std::cos(a) + v.y * std::sin(a));
  }
  return d - r * std::cos(kPi / n);
}

// Smallest triangle area relative to its longest edge squared (a sliver test).
double min_shape_quality(const TriangleMesh& m) {
  double q = 1e300;
  for (std::size_t t = 0; t < m.n_triangles(); ++t) {
    const Vec3 a = m.vertex(t, 0), b = m.vertex(t, 1), c = m.vertex(t, 2);
    const double l2 = std::max({norm2(b - a), norm2(c - b), norm2(a - c)});
    q = std::min(q, m.area(t) / l2);
  }
  return q;
}

// Area of the triangles facing down (n_z < 0), projected on xy.
double downward_area(const TriangleMesh& m) {
  double a = 0.0;
  for (std::size_t t = 0; t < m.n_triangles(); ++t) {
    const Vec3 c = cross(m.vertex(t, 1) - m.vertex(t, 0), m.vertex(t, 2) - m.vertex(t, 0));
    if (c.z < 0.0) a -= 0.5 * c.z;
  }
  return a;
}

// A plate surface is an oriented manifold with boundary: no directed edge twice, no edge
// on more than two triangles, and every boundary edge on the disc polygon at z = 0.
void expect_plate_surface(const TriangleMesh& m, double radius, const std::string& what,
                          int n = kDefaultRingSegments) {
  for (const auto& [e, c] : directed_edges(m)) ASSERT_EQ(c, 1) << what << ": inconsistent edge";
  int boundary = 0;
  for (const auto& [e, c] : undirected_edges(m)) {
    ASSERT_LE(c, 2) << what;
    if (c == 1) {
      ++boundary;
      for (const auto v : {e.first, e.second}) {
        EXPECT_NEAR(polygon_gap(m.vertices[v], radius, n), 0.0, 1e-12 * radius) << what;
        EXPECT_EQ(m.vertices[v].z, 0.0) << what;
      }
    }
  }
  EXPECT_GT(boundary, 0) << what;
  EXPECT_GT(min_shape_quality(m), 1e-6) << what << ": sliver triangle";
}

// Point of the highest non-vertical triangle above (x, y); z is NaN where there is none.
Vec3 surface_above(const TriangleMesh& m, double x, double y) {
  double best = NAN;
  for (std::size_t t = 0; t < m.n_triangles(); ++t) {
    const Vec3 a = m.vertex(t, 0), b = m.vertex(t, 1), c = m.vertex(t, 2);
    const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
    if (std::fabs(det) < 1e-18) continue;  // vertical
    const double u = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
    const double v = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
    if (u < -1e-12 || v < -1e-12 || u + v > 1 + 1e-12) continue;
    const double z = a.z + u * (b.z - a.z) + v * (c.z - a.z);
    if (!(z <= best)) best = z;
  }
  return {x, y, best};
}

// Sorted distinct values, merging those closer than tol.
std::vector<double> distinct(std::vector<double> v, double tol) {
  std::sort(v.begin(), v.end());
  std::vector<double> out;
  for (const double x : v)
    if (out.empty() || x - out.back() > tol) out.push_back(x);
  return out;
}

// ---------------------------------------------------------------- ring

TEST(Ring, VolumeIsAnnulusTimesPolygonFactor) {
  for (const int n : {kDefaultRingSegments, 7, 4}) {
    const TriangleMesh m = make_ring(kRi, kRo, -kHalfHeight, kHalfHeight, n);
    EXPECT_EQ(m.n_triangles(), 8u * n);
    EXPECT_EQ(m.vertices.size(), 4u * n);
    const double exact = kPi * (kRo * kRo - kRi * kRi) * 2.0 * kHalfHeight;
    const double factor = n / (2.0 * kPi) * std::sin(2.0 * kPi / n);  // inscribed n-gon
    const double v = enclosed_volume(m);
    EXPECT_NEAR(v, exact * factor, 1e-9 * exact) << n << " segments";
  }
}

TEST(Ring, ClosedAndConsistentlyOriented) {
  const TriangleMesh m = make_ring(kRi, kRo, 0.0, kHalfHeight);
  for (const auto& [e, n] : undirected_edges(m)) EXPECT_EQ(n, 2);
  for (const auto& [e, n] : directed_edges(m)) EXPECT_EQ(n, 1);
  EXPECT_GT(min_shape_quality(m), 1e-3);
}

TEST(Ring, VerticesOnTheCirclesAndNormalsOutOfTheSolid) {
  const TriangleMesh m = make_ring(kRi, kRo, 0.0, kHalfHeight);
  int inner = 0;
  for (const auto& v : m.vertices) {
    if (radius_xy(v) < 0.5 * (kRi + kRo)) {
      ++inner;
      EXPECT_NEAR(radius_xy(v), kRi, 1e-12 * kRi);
    } else {
      EXPECT_NEAR(radius_xy(v), kRo, 1e-12 * kRo);
    }
  }
  EXPECT_EQ(inner, 2 * kDefaultRingSegments);
  int n_inner = 0, n_outer = 0, n_top = 0, n_bottom = 0;
  for (std::size_t t = 0; t < m.n_triangles(); ++t) {
    const Vec3 n = m.normal(t);
    const Vec3 c = (m.vertex(t, 0) + m.vertex(t, 1) + m.vertex(t, 2)) / 3.0;
    const Vec3 radial = Vec3{c.x, c.y, 0.0} / radius_xy(c);
    if (std::fabs(n.z) > 0.5) {
      (n.z > 0 ? n_top : n_bottom)++;
      EXPECT_NEAR(std::fabs(n.z), 1.0, 1e-12);
      EXPECT_NEAR(c.z, n.z > 0 ? kHalfHeight : 0.0, 1e-15);
    } else if (radius_xy(c) < 0.5 * (kRi + kRo)) {
      ++n_inner;
      EXPECT_LT(dot(n, radial), -0.999);  // towards the axis, where the particles are
    } else {
      ++n_outer;
      EXPECT_GT(dot(n, radial), 0.999);
    }
  }
  EXPECT_EQ(n_inner, 2 * kDefaultRingSegments);
  EXPECT_EQ(n_outer, 2 * kDefaultRingSegments);
  EXPECT_EQ(n_top, 2 * kDefaultRingSegments);
  EXPECT_EQ(n_bottom, 2 * kDefaultRingSegments);
}

TEST(Ring, DefaultSegmentsKeepSagittaBelowTenMicrometres) {
  // Sagitta R (1 - cos(pi / n)) below 0.01 mm at the box radius 31.75 mm.
  EXPECT_LT(chord_sagitta(kRi, kDefaultRingSegments), 1e-5);
  EXPECT_NEAR(chord_sagitta(kRi, kDefaultRingSegments), kRi * (1 - std::cos(kPi / 128)), 1e-18);
  EXPECT_EQ(segments_for_sagitta(kRi, 1e-5), kDefaultRingSegments);
  EXPECT_GT(chord_sagitta(kRi, kDefaultRingSegments - 4), 1e-5);
}

TEST(Ring, BadInputNamesTheArgument) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no InputError");
  };
  EXPECT_NE(message([] { make_ring(0.0, kRo, 0, 1e-2); }).find("inner_radius"), std::string::npos);
  EXPECT_NE(message([] { make_ring(kRi, kRi, 0, 1e-2); }).find("outer_radius"), std::string::npos);
  EXPECT_NE(message([] { make_ring(kRi, kRo, 1e-2, 1e-2); }).find("z_top"), std::string::npos);
  EXPECT_NE(message([] { make_ring(kRi, kRo, NAN, 1e-2); }).find("z_bottom"), std::string::npos);
  EXPECT_NE(message([] { make_ring(kRi, kRo, 0, 1e-2, 2); }).find("segments"), std::string::npos);
}

// ---------------------------------------------------------------- ribs

// x positions of the vertical rib faces whose normal is sign * x.
std::vector<double> rib_faces(const TriangleMesh& m, double sign) {
  std::vector<double> x;
  for (std::size_t t = 0; t < m.n_triangles(); ++t)
    if (std::fabs(m.normal(t).x - sign) < 1e-12) x.push_back(m.vertex(t, 0).x);
  return distinct(x, 1e-12);
}

TEST(RibPlates, SpacingIsFactorTimesLargestDiameter) {
  for (const auto& [type, factor] : {std::pair<std::string, double>{"R1.5", 1.5},
                                     {"R4.8", 4.8},
                                     {"T1.5", 1.5},
                                     {"T4.8", 4.8},
                                     {"R2.0", 2.0}}) {
    const PlateSpec s = parse_plate_type(type);
    const double spacing = factor * s.d_max;
    EXPECT_NEAR(rib_spacing(s), spacing, 1e-15 * spacing) << type;
    const PlateGeometry g = make_plate(s);
    expect_plate_surface(g.mesh, 0.5 * s.diameter, type);
    const auto left = rib_faces(g.mesh, -1.0), right = rib_faces(g.mesh, 1.0);
    ASSERT_EQ(left.size(), right.size()) << type;
    ASSERT_GE(left.size(), 3u) << type;
    for (std::size_t i = 0; i < left.size(); ++i) {
      EXPECT_NEAR(right[i] - left[i], s.rib_width, 1e-12 * s.rib_width) << type;
      // Pattern symmetric about x = 0, a rib on the axis.
      EXPECT_NEAR(left[i], -right[right.size() - 1 - i], 1e-15) << type;
      if (i > 0) {
        EXPECT_NEAR(left[i] - left[i - 1], spacing, 1e-12 * spacing) << type;
        EXPECT_NEAR(right[i] - right[i - 1], spacing, 1e-12 * spacing) << type;
      }
    }
    // Every rib whose width fits inside the disc is there.
    const double r = 0.5 * s.diameter;
    EXPECT_GT(right.back() + spacing, r - 1e-12) << type;
    EXPECT_LT(right.back(), r) << type;
  }
  EXPECT_EQ(rib_spacing(parse_plate_type("N")), 0.0);
}

TEST(RibPlates, HeightsAreTheParametersAndTIsTaller) {
  for (const std::string type : {"R1.5", "R4.8", "T1.5", "T4.8"}) {
    const PlateSpec s = parse_plate_type(type);
    const double h = type[0] == 'T' ? s.rib_height_t : s.rib_height_r;
    EXPECT_EQ(projection_height(s), h) << type;
    const PlateGeometry g = make_plate(s);
    double top = 0.0;
    for (const auto& v : g.mesh.vertices) {
      EXPECT_TRUE(v.z == 0.0 || std::fabs(v.z - h) <= 1e-15) << type << " z = " << v.z;
      top = std::max(top, v.z);
    }
    EXPECT_NEAR(top, h, 1e-15) << type;
  }
  PlateSpec r = parse_plate_type("R1.5"), t = parse_plate_type("T1.5");
  EXPECT_GT(projection_height(t), projection_height(r));
  // Heights follow their parameters.
  r.rib_height_r = 0.7e-3;
  t.rib_height_t = 2.5e-3;
  EXPECT_EQ(projection_height(r), 0.7e-3);
  EXPECT_EQ(projection_height(t), 2.5e-3);
  double top = 0.0;
  for (const auto& v : make_plate(t).mesh.vertices) top = std::max(top, v.z);
  EXPECT_NEAR(top, 2.5e-3, 1e-15);
}

// ---------------------------------------------------------------- sawtooth

TEST(SawtoothPlate, ProfileWithinBoundsPeaksEveryBaseUnitSlope) {
  const PlateSpec s = parse_plate_type("S");
  const PlateGeometry g = make_plate(s);
  const double r = 0.5 * s.diameter, h = s.sawtooth_height;
  EXPECT_EQ(projection_height(s), h);
  expect_plate_surface(g.mesh, r, "S");
  std::vector<double> peaks;
  for (const auto& v : g.mesh.vertices) {
    EXPECT_LE(polygon_gap(v, r, s.segments), 1e-12 * r);  // inside the disc polygon
    EXPECT_GE(v.z, 0.0);
    EXPECT_LE(v.z, h);
    if (std::fabs(v.z - h) <= 1e-12 * h) peaks.push_back(v.x);  // ridge ends
  }
  // Ridges (ending on the rim) every base length, one on the axis.
  peaks = distinct(peaks, 1e-9);
  ASSERT_GE(peaks.size(), 20u);
  for (std::size_t i = 1; i < peaks.size(); ++i)
    EXPECT_NEAR(peaks[i] - peaks[i - 1], s.sawtooth_base, 1e-12 * s.sawtooth_base);
  EXPECT_NEAR(*std::min_element(peaks.begin(), peaks.end(),
                                [](double a, double b) { return std::fabs(a) < std::fabs(b); }),
              0.0, 1e-15);
  // The surface over a grid of points is the symmetric triangle wave
  // z = h (1 - |x - k base| / (base / 2)), k the nearest peak: valleys at z = 0 half way.
  int sampled = 0;
  double z_lo = 1e300, z_hi = -1e300;
  for (double x = -0.9 * r; x <= 0.9 * r; x += 0.37e-3)
    for (double y = -0.4 * r; y <= 0.4 * r; y += 2.3e-3) {
      const double k = std::round(x / s.sawtooth_base);
      const double expected =
          h * (1 - std::fabs(x - k * s.sawtooth_base) / (0.5 * s.sawtooth_base));
      const Vec3 q = surface_above(g.mesh, x, y);
      ASSERT_TRUE(q.z == q.z) << "no surface above " << x << " " << y;
      EXPECT_NEAR(q.z, expected, 1e-12) << x << " " << y;
      z_lo = std::min(z_lo, q.z);
      z_hi = std::max(z_hi, q.z);
      ++sampled;
    }
  EXPECT_GT(sampled, 1000);
  EXPECT_LT(z_lo, 0.02 * h);
  EXPECT_GT(z_hi, 0.98 * h);
  // Flanks slope height / (base / 2) = 1.5 / 1.5 = 1, rise along x only; skirt vertical.
  int flanks = 0, skirt = 0;
  for (std::size_t t = 0; t < g.mesh.n_triangles(); ++t) {
    const Vec3 n = g.mesh.normal(t);
    if (n.z > 1e-6) {
      ++flanks;
      EXPECT_NEAR(std::fabs(n.x / n.z), h / (0.5 * s.sawtooth_base), 1e-9);
      EXPECT_NEAR(n.y, 0.0, 1e-9);
    } else {
      ++skirt;
      EXPECT_NEAR(n.z, 0.0, 1e-12);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(polygon_gap(g.mesh.vertex(t, k), r, s.segments), 0.0, 1e-12 * r);  // rim
    }
  }
  EXPECT_GT(flanks, 0);
  EXPECT_GT(skirt, 0);
}

TEST(SawtoothPlate, FollowsItsParameters) {
  PlateSpec s = parse_plate_type("S");
  s.sawtooth_base = 4e-3;
  s.sawtooth_height = 1e-3;
  const PlateGeometry g = make_plate(s);
  for (std::size_t t = 0; t < g.mesh.n_triangles(); ++t) {
    const Vec3 n = g.mesh.normal(t);
    if (n.z > 1e-6) {
      EXPECT_NEAR(std::fabs(n.x / n.z), 0.5, 1e-9);  // 1 mm / 2 mm
    }
  }
  double top = 0.0;
  for (const auto& v : g.mesh.vertices) top = std::max(top, v.z);
  EXPECT_NEAR(top, 1e-3, 1e-15);
}

// ---------------------------------------------------------------- areas

TEST(PlateArea, FlatPlateIsTheDiscPolygon) {
  const PlateSpec s = parse_plate_type("N");
  const PlateGeometry g = make_plate(s);
  const double r = 0.5 * s.diameter;
  const double polygon = inscribed_polygon_area(r, s.segments);
  EXPECT_NEAR(polygon, 0.5 * 128 * r * r * std::sin(2 * kPi / 128), 1e-15 * polygon);
  EXPECT_NEAR(horizontal_area(g.mesh), polygon, 1e-12 * polygon);
  const double disc = kPi * s.diameter * s.diameter / 4;
  EXPECT_NEAR(horizontal_area(g.mesh), disc, 1e-3 * disc);
  EXPECT_EQ(projection_height(s), 0.0);
  for (const auto& v : g.mesh.vertices) EXPECT_EQ(v.z, 0.0);
  expect_plate_surface(g.mesh, r, "N");
}

TEST(PlateArea, ProjectionsAddNoProjectedArea) {
  // The mesh holds only the topmost surface: base strips between projections, rib tops or
  // tooth flanks, and vertical walls; nothing faces down and nothing is hidden.
  for (const std::string type : {"R1.5", "R4.8", "T1.5", "T4.8", "S", "F"}) {
    const PlateSpec s = parse_plate_type(type);
    const PlateGeometry g = make_plate(s);
    const double polygon = inscribed_polygon_area(0.5 * s.diameter, s.segments);
    const double disc = kPi * s.diameter * s.diameter / 4;
    EXPECT_NEAR(horizontal_area(g.mesh), polygon, 1e-12 * polygon) << type;
    EXPECT_NEAR(horizontal_area(g.mesh), disc, 1e-3 * disc) << type;
    EXPECT_EQ(downward_area(g.mesh), 0.0) << type;
  }
}

// ---------------------------------------------------------------- fixed balls

TEST(FixedBallPlate, DenseNonOverlappingLayerInsideTheDisc) {
  const PlateSpec s = parse_plate_type("F");
  const PlateGeometry g = make_plate(s);
  const double r = 0.5 * s.ball_diameter, big_r = 0.5 * s.diameter;
  EXPECT_EQ(g.ball_radius, r);
  EXPECT_EQ(projection_height(s), s.ball_diameter);
  const auto& c = g.ball_centres;
  ASSERT_GT(c.size(), 100u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(c[i].z, r);  // resting on the base face
    // Inside the disc polygon (its inscribed circle), hence inside the disc.
    EXPECT_LE(radius_xy(c[i]) + r, big_r * std::cos(kPi / s.segments));
    for (std::size_t j = i + 1; j < c.size(); ++j)
      ASSERT_GE(norm(c[j] - c[i]), 2 * r * (1 - 1e-12)) << i << " " << j;
  }
  // Areal coverage N r^2 / R^2 of the plate disc; docs/geometry.md states 0.80.
  const double coverage = c.size() * r * r / (big_r * big_r);
  EXPECT_GT(coverage, 0.80);
  std::printf("F plate: %zu balls, areal coverage %.4f\n", c.size(), coverage);
  // The base face is the flat disc.
  EXPECT_NEAR(horizontal_area(g.mesh), inscribed_polygon_area(big_r, s.segments),
              1e-12 * big_r * big_r);
}

TEST(FixedBallPlate, ArrangementFollowsTheSeed) {
  PlateSpec s = parse_plate_type("F");
  s.seed = 7;
  const PlateGeometry a = make_plate(s), b = make_plate(s);
  ASSERT_EQ(a.ball_centres.size(), b.ball_centres.size());
  for (std::size_t i = 0; i < a.ball_centres.size(); ++i) {
    EXPECT_EQ(a.ball_centres[i].x, b.ball_centres[i].x);
    EXPECT_EQ(a.ball_centres[i].y, b.ball_centres[i].y);
  }
  s.seed = 8;
  const PlateGeometry c = make_plate(s);
  EXPECT_TRUE(c.ball_centres.size() != a.ball_centres.size() ||
              c.ball_centres[0].x != a.ball_centres[0].x);
  const double r = c.ball_radius, big_r = 0.5 * s.diameter;
  EXPECT_GT(c.ball_centres.size() * r * r / (big_r * big_r), 0.80);
}

// ---------------------------------------------------------------- placement

TEST(PlacePlate, FacingDownRotatesAboutXAndIsAbsolute) {
  const PlateGeometry ref = make_plate(parse_plate_type("F"));
  PlateGeometry g = ref;
  const double z_cap = 31.75e-3;
  place_plate(g, 5e-3, false);
  place_plate(g, z_cap, true);
  EXPECT_EQ(g.base_z, z_cap);
  EXPECT_TRUE(g.facing_down);
  for (std::size_t i = 0; i < g.mesh.vertices.size(); ++i) {
    const Vec3 a = ref.mesh.vertices[i], b = g.mesh.vertices[i];
    EXPECT_EQ(b.x, a.x);
    EXPECT_EQ(b.y, -a.y);
    EXPECT_NEAR(b.z, z_cap - a.z, 1e-17);
  }
  for (std::size_t i = 0; i < g.ball_centres.size(); ++i) {
    EXPECT_EQ(g.ball_centres[i].x, ref.ball_centres[i].x);
    EXPECT_EQ(g.ball_centres[i].y, -ref.ball_centres[i].y);
    EXPECT_NEAR(g.ball_centres[i].z, z_cap - ref.ball_radius, 1e-17);
  }
  // The base now faces down, towards the particles below the cap.
  EXPECT_EQ(horizontal_area(g.mesh), 0.0);
  EXPECT_NEAR(downward_area(g.mesh), horizontal_area(ref.mesh), 1e-12 * horizontal_area(ref.mesh));
  // Back to facing up at z = 0 gives the plate frame again.
  place_plate(g, 0.0, false);
  for (std::size_t i = 0; i < g.mesh.vertices.size(); ++i) {
    EXPECT_EQ(g.mesh.vertices[i].x, ref.mesh.vertices[i].x);
    EXPECT_EQ(g.mesh.vertices[i].y, ref.mesh.vertices[i].y);
    EXPECT_NEAR(g.mesh.vertices[i].z, ref.mesh.vertices[i].z, 1e-17);
  }
}

TEST(PlacePlate, RibsStillRunAlongYWhenFacingDown) {
  PlateGeometry g = make_plate(parse_plate_type("T4.8"));
  const auto left = rib_faces(g.mesh, -1.0);
  place_plate(g, 20e-3, true);
  EXPECT_EQ(rib_faces(g.mesh, -1.0), left);  // x positions and normals of rib sides unchanged
  double lowest = 1e300;
  for (const auto& v : g.mesh.vertices) lowest = std::min(lowest, v.z);
  EXPECT_NEAR(lowest, 20e-3 - parse_plate_type("T4.8").rib_height_t, 1e-15);
}

// ---------------------------------------------------------------- bad input

class PlateInput : public gb_test::TempDirTest {
 protected:
  PlateInput() : TempDirTest("dem_geometry") {}
  std::string square_stl(const std::string& name, double width_mm) const {
    const double h = 0.5 * width_mm;
    const std::vector<std::array<Vec3, 3>> soup{{Vec3{-h, -h, 0}, Vec3{h, -h, 0}, Vec3{h, h, 0}},
                                                {Vec3{-h, -h, 0}, Vec3{h, h, 0}, Vec3{-h, h, 0}}};
    const std::string path = (dir_ / name).string();
    write_stl_binary(path, TriangleMesh::from_soup(soup, 0.0));
    return path;
  }
  static std::string error_of(const PlateSpec& s) {
    try {
      make_plate(s);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no InputError";
  }
};

TEST_F(PlateInput, UnknownTypeListsTheAllowedOnes) {
  try {
    parse_plate_type("X");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "plate type 'X' is unknown; allowed: N, R1.5, R4.8, T1.5, T4.8, S, F, STL");
  }
  for (const std::string bad : {"", "W", "n", "R", "Rx", "R1.5.2", "R-1", "T1e3", "R inf"})
    EXPECT_THROW(parse_plate_type(bad), InputError) << "'" << bad << "'";
  try {
    parse_plate_type("R0");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plate type 'R0'"), std::string::npos);
  }
  PlateSpec s;
  s.type = "Q";
  EXPECT_NE(error_of(s).find("plate type 'Q' is unknown"), std::string::npos);
  for (const std::string ok : {"N", "R1.5", "R4.8", "T1.5", "T4.8", "S", "F", "STL", "R2", "T.5"})
    EXPECT_EQ(parse_plate_type(ok).type, ok);
}

TEST_F(PlateInput, StlWiderThanTheBoxIsRejected) {
  PlateSpec s = parse_plate_type("STL");
  s.stl_path = square_stl("wide.stl", 70.0);
  s.stl_scale = 1e-3;
  const std::string e = error_of(s);
  EXPECT_NE(e.find("plate STL '" + s.stl_path + "' is 70 mm wide; the box diameter is 63.5 mm"),
            std::string::npos)
      << e;
  // 40 mm wide fits (its corners reach 28.3 mm from the axis); its height is 0.
  s.stl_path = square_stl("fits.stl", 40.0);
  const PlateGeometry g = make_plate(s);
  EXPECT_EQ(g.mesh.n_triangles(), 2u);
  EXPECT_NEAR(horizontal_area(g.mesh), 1.6e-3, 1e-9);
  EXPECT_EQ(projection_height(s), 0.0);
  // 50 mm wide is narrower than the box, but its corners (35.4 mm) do not fit the circle.
  s.stl_path = square_stl("corners.stl", 50.0);
  EXPECT_NE(error_of(s).find("from the box axis; the box radius is 31.75 mm"), std::string::npos)
      << error_of(s);
  s.stl_path = (dir_ / "missing.stl").string();
  EXPECT_THROW(make_plate(s), InputError);
  s.stl_path.clear();
  EXPECT_NE(error_of(s).find("stl_path"), std::string::npos);
  s.stl_path = square_stl("fits.stl", 40.0);
  s.stl_scale = 0.0;
  EXPECT_NE(error_of(s).find("stl_scale"), std::string::npos);
}

TEST_F(PlateInput, DimensionsOutOfRangeNameTheParameter) {
  PlateSpec s = parse_plate_type("R1.5");
  s.rib_width = 3e-3;  // wider than the spacing 2.97 mm
  EXPECT_NE(error_of(s).find("rib_width"), std::string::npos) << error_of(s);
  s = parse_plate_type("T1.5");
  s.rib_height_t = -1.0;
  EXPECT_NE(error_of(s).find("rib_height_t"), std::string::npos);
  s = parse_plate_type("R4.8");
  s.rib_height_r = 0.0;
  EXPECT_NE(error_of(s).find("rib_height_r"), std::string::npos);
  s.rib_height_r = 1e-3;
  s.d_max = NAN;
  EXPECT_NE(error_of(s).find("d_max"), std::string::npos);
  s = parse_plate_type("S");
  s.sawtooth_height = 0.0;
  EXPECT_NE(error_of(s).find("sawtooth_height"), std::string::npos);
  s = parse_plate_type("S");
  s.sawtooth_base = -3e-3;
  EXPECT_NE(error_of(s).find("sawtooth_base"), std::string::npos);
  s = parse_plate_type("F");
  s.ball_diameter = 70e-3;
  EXPECT_NE(error_of(s).find("ball_diameter"), std::string::npos);
  s = parse_plate_type("N");
  s.diameter = 0.0;
  EXPECT_NE(error_of(s).find("diameter"), std::string::npos);
  s = parse_plate_type("N");
  s.segments = 2;
  EXPECT_NE(error_of(s).find("segments"), std::string::npos);
  PlateGeometry g = make_plate(parse_plate_type("N"));
  EXPECT_THROW(place_plate(g, NAN, false), InputError);
}

}  // namespace
