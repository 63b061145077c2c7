#pragma once
// Linear elastic boundary plates solved with deal.II (3D small-strain elasticity, PETSc
// linear algebra). This header is deal.II-free, so that the coupling layer and the scenario
// mains can include it without deal.II's compile cost; the deal.II objects live behind a
// pimpl in elastic_plate.cc.
//
// Plate frame: the particle-facing base face of the plate is the plane z = 0, projections
// (ribs, teeth) rise above it to +z, the solid body fills -thickness <= z <= 0 inside the disc
// x^2 + y^2 <= (diameter / 2)^2. This is the frame of dem::PlateSpec / make_plate() (see
// lab/box_geometry.h), so the FE surface and the rigid DEM plate of the same spec coincide.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "lab/box_geometry.h"
#include "dem/triangle_mesh.h"
#include "dem/vec3.h"

namespace fem {

struct ElasticMaterial {
  std::string name = "steel";
  double youngs_modulus = 200e9;  // Pa; infinity means rigid (no FE body is built)
  double poisson_ratio = 0.3;     // in (-1, 0.5)
  double density = 7850.0;        // kg/m3

  bool rigid() const;
  // "rigid", "steel" (200 GPa, 0.3, 7850), "aluminium" (70 GPa, 0.33, 2700),
  // "gypsum" (printed gypsum: 2900 MPa, 0.27, 1600), "photopolymer" (2000 MPa assumed, 0.39, 1200;
  // override E / nu / density for a given resin). Throws std::invalid_argument naming the
  // allowed names otherwise.
  static ElasticMaterial named(const std::string& name);
  // Throws std::invalid_argument naming `where` and the allowed range when E <= 0 or nu is
  // outside (-1, 0.5).
  void validate(const std::string& where) const;
};

enum class PlateSupport {
  back_face_fixed,  // every displacement component zero on the back face z = -thickness
                    // (bottom plate seated on the box base, top plate fixed to the cap body)
  clamped_rim,      // every component zero on the lateral rim (Kirchhoff check)
  simple_rim        // u_z = 0 on the lower rim edge circle, in-plane rigid modes removed
                    // without constraining bending (Kirchhoff check)
};

struct PlateMeshSpec {
  dem::PlateSpec plate;       // shape of the particle face: N, R*, T*, S (F: flat, balls ride on it)
  double thickness = 5e-3;    // m, > 0
  double cell_size = 0.0;     // target element edge in the disc plane (m); 0: automatic
  int layers = 2;             // elements through the thickness, >= 1
  int degree = 2;             // polynomial degree of the displacement, 1 or 2
  std::string mesh_file;      // optional Gmsh .msh volume mesh in the plate frame, replacing the
                              // generated one (physical surface 1: particle face, 2: back face)
  // Throws std::invalid_argument naming the parameter and the allowed range.
  void validate(const std::string& where) const;
};

// Summary of the last static solve.
struct PlateSolveInfo {
  dem::Vec3 applied_force, applied_moment;    // sum of the nodal loads, moment about the origin
  dem::Vec3 reaction_force, reaction_moment;  // support reactions (they balance the loads)
  double strain_energy = 0.0;                 // 0.5 u . K u (J)
  double residual = 0.0;                      // |K u - f| / |f| of the linear solve
  bool refined = false;                       // one step of iterative refinement was needed
};

class ElasticPlate {
 public:
  // Builds the mesh, assembles K, applies the support and factorises K once (sparse direct
  // solver through PETSc); every later solve reuses the factorisation. Throws
  // std::invalid_argument for bad input (naming `where` and the parameter) and
  // std::runtime_error when a mesh file does not load (naming the file).
  ElasticPlate(const PlateMeshSpec& spec, const ElasticMaterial& material, PlateSupport support,
               const std::string& where = "plate");
  ~ElasticPlate();
  ElasticPlate(const ElasticPlate&) = delete;
  ElasticPlate& operator=(const ElasticPlate&) = delete;

  // The particle-facing FE boundary (base face and projections) as triangles: hexahedral
  // faces split into two triangles, tetrahedral faces as they are. Vertex k is an FE mesh
  // vertex; its displacement is the FE displacement there. Triangles are wound so that
  // mesh.normal(t) points out of the body (towards the particles).
  const dem::TriangleMesh& surface() const;

  std::size_t n_dofs() const;
  std::size_t n_cells() const;

  // Static solve for point loads at the surface vertices (one force per surface vertex, N, in
  // the plate frame). Loads at vertices lying on a fixed support are taken by the support.
  const PlateSolveInfo& solve(const std::vector<dem::Vec3>& vertex_forces);
  // Static solve for a uniform pressure p (Pa) on the flat base face z = 0 (pushing along -z).
  const PlateSolveInfo& solve_uniform_pressure(double p);

  // The result of the last solve as doubles (the DoF values, then the PlateSolveInfo), and
  // its inverse: a process that did not solve takes over the result of one that did (the
  // same plate and loads on both); afterwards every query answers as after that solve.
  std::vector<double> solution_state() const;
  void set_solution_state(const std::vector<double>& state);

  // Displacement of each surface vertex from the last solve (plate frame, m).
  const std::vector<dem::Vec3>& surface_displacements() const;
  // FE displacement at a point of the body (plate frame); throws if the point is outside.
  dem::Vec3 displacement_at(const dem::Vec3& point) const;
  const PlateSolveInfo& last_solve() const;

  // Writes the volume mesh of the last solve as a VTK .vtu file (written to path + ".tmp"
  // then renamed), points mapped to world coordinates x_world = R x_plate + t (R row-major).
  // PointData "displacement" (m, world axes), "von_mises" (Pa), "sigma_zz" (Pa, world z);
  // the particle-facing surface traction is written by the coupling layer.
  void write_vtu(const std::string& path, const std::array<double, 9>& rotation,
                 const dem::Vec3& translation) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Kirchhoff thin-plate centre deflections under uniform pressure q of a circular plate of
// radius a, thickness h: clamped q a^4 / (64 D), simply supported (5 + nu) / (1 + nu) times
// that, D = E h^3 / (12 (1 - nu^2)).
double kirchhoff_clamped_deflection(double q, double a, double h, double E, double nu);
double kirchhoff_simply_supported_deflection(double q, double a, double h, double E, double nu);

}  // namespace fem
