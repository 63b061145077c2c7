#include "fem/elastic_plate.h"

#include <deal.II/base/function.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/utilities.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_simplex_p.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_fe.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/petsc_sparse_matrix.h>
#include <deal.II/lac/sparse_matrix.h>
#include <deal.II/lac/sparsity_pattern.h>
#include <deal.II/lac/vector.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/data_postprocessor.h>
#include <deal.II/numerics/vector_tools.h>

#include <gmsh.h>
#include <petscksp.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "dem/errors.h"
#include "io/number_format.h"

namespace fem {

using namespace dealii;

namespace {

// Boundary ids. A user .msh gives physical surface 1 (particle face) and 2 (back face);
// deal.II leaves untagged boundary faces at id 0, which is the rim.
constexpr types::boundary_id kRimId = 0;
constexpr types::boundary_id kParticleId = 1;
constexpr types::boundary_id kBackId = 2;

// Coordinates closer than this fraction of the plate diameter are equal (face classification,
// support points on the rim circle).
constexpr double kGeomTolRelative = 1e-7;

// Default in-plane element edge: a twentieth of the diameter (3.2 mm for the 63.5 mm box),
// about 1.6 ball diameters; see docs/fem.md for the cost of finer meshes.
constexpr double kAutoCellsPerDiameter = 20.0;

std::string num(double v) { return dem::format_number(v, 6); }

[[noreturn]] void bad(const std::string& where, const std::string& what) {
  throw std::invalid_argument(where + ": " + what);
}

void petsc_check(PetscErrorCode ierr, const char* call) {
  if (ierr != 0)
    throw std::runtime_error(std::string("PETSc call ") + call + " failed with error code " +
                             std::to_string(static_cast<int>(ierr)));
}

// The callers are plain programs and GoogleTest mains that never initialise PETSc: do it on
// first use (PETSc initialises MPI when nobody did). PETSc's signal handler is switched off
// so that the DEM programs keep their own SIGINT / SIGTERM handling (checkpoint on stop).
void ensure_petsc() {
  PetscBool initialised = PETSC_FALSE;
  petsc_check(PetscInitialized(&initialised), "PetscInitialized");
  if (initialised) return;
  petsc_check(PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr), "PetscOptionsSetValue");
  petsc_check(PetscInitializeNoArguments(), "PetscInitializeNoArguments");
}

double target_cell_size(const PlateMeshSpec& s) {
  return s.cell_size > 0.0 ? s.cell_size : s.plate.diameter / kAutoCellsPerDiameter;
}

// ------------------------------------------------------------------------------------------
// Meshes

// Flat disc (N, F): deal.II's balanced 2D ball (12 cells of similar size, boundary vertices
// on the circle) refined until no cell edge exceeds the target size, flattened and extruded
// to `layers` slices over -thickness <= z <= 0. The mesh is used with a linear mapping, so
// the rim is the polygon through the boundary vertices and every face is planar.
void build_flat_hex_mesh(const PlateMeshSpec& s, Triangulation<3>& tria) {
  const double radius = 0.5 * s.plate.diameter;
  const double h = target_cell_size(s);
  Triangulation<2> disc;
  GridGenerator::hyper_ball_balanced(disc, Point<2>(), radius);
  for (int level = 0; level < 12; ++level) {
    double longest = 0.0;
    for (const auto& cell : disc.active_cell_iterators())
      for (unsigned int l = 0; l < cell->n_lines(); ++l)
        longest = std::max(longest, cell->line(l)->diameter());
    if (longest <= h * (1.0 + 1e-9)) break;
    disc.refine_global(1);
  }
  Triangulation<2> flat;
  GridGenerator::flatten_triangulation(disc, flat);
  std::vector<double> z(static_cast<std::size_t>(s.layers) + 1);
  for (int k = 0; k <= s.layers; ++k)
    z[static_cast<std::size_t>(k)] = -s.thickness + s.thickness * k / s.layers;
  GridGenerator::extrude_triangulation(flat, z, tria);
}

// Plates with a relief (R, T, S; dem::plate_relief): the Gmsh OpenCASCADE kernel builds the
// disc body with its prisms (shapes exactly as dem::make_plate builds them, but on the true
// circle instead of the 128-gon) and meshes it with linear tetrahedra, which become the
// deal.II triangulation.
void build_gmsh_mesh_unguarded(const PlateMeshSpec& s, const dem::PlateRelief& relief,
                               Triangulation<3>& tria) {
  const dem::PlateSpec& p = s.plate;
  const double radius = 0.5 * p.diameter;
  const double t = s.thickness;
  const double h = target_cell_size(s);
  // Elements on the projections no larger than their smallest dimension.
  const double feature = std::min(h, relief.feature);
  const double height = relief.height;

  gmsh::initialize(0, nullptr, false);
  struct Finalize {
    ~Finalize() { gmsh::finalize(); }
  } finalize;
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::option::setNumber("General.Verbosity", 1);
  gmsh::option::setNumber("General.NumThreads", 1);
  gmsh::model::add("plate");
  namespace occ = gmsh::model::occ;
  gmsh::vectorpair out;
  std::vector<gmsh::vectorpair> out_map;
  const double margin = relief.margin;  // tools reach past the disc, then get clipped

  if (relief.body == dem::PlateRelief::Body::ridges) {
    // Each ridge a box across the disc along y, clipped to the disc, fused with the body.
    gmsh::vectorpair ribs;
    for (const auto& r : relief.ridges)
      ribs.push_back({3, occ::addBox(r.x0, -radius - margin, 0.0, r.width,
                                     p.diameter + 2 * margin, height)});
    const int clip = occ::addCylinder(0, 0, 0, 0, 0, height, radius);
    occ::intersect(ribs, {{3, clip}}, out, out_map);
    const int body = occ::addCylinder(0, 0, -t, 0, 0, t, radius);
    gmsh::vectorpair clipped = out;
    occ::fuse({{3, body}}, clipped, out, out_map);
  } else {
    // A profile z(x): closed at z = -thickness, extruded along y and intersected with the
    // disc cylinder: one solid.
    const double y0 = -radius - margin;
    std::vector<int> pts;
    pts.push_back(occ::addPoint(relief.profile.front()[0], y0, -t));
    for (const auto& xz : relief.profile) pts.push_back(occ::addPoint(xz[0], y0, xz[1]));
    pts.push_back(occ::addPoint(relief.profile.back()[0], y0, -t));
    std::vector<int> lines;
    for (std::size_t i = 0; i < pts.size(); ++i)
      lines.push_back(occ::addLine(pts[i], pts[(i + 1) % pts.size()]));
    const int loop = occ::addCurveLoop(lines);
    const int face = occ::addPlaneSurface({loop});
    gmsh::vectorpair ext;
    occ::extrude({{2, face}}, 0.0, p.diameter + 2 * margin, 0.0, ext);
    gmsh::vectorpair prism;
    for (const auto& dt : ext)
      if (dt.first == 3) prism.push_back(dt);
    const int clip = occ::addCylinder(0, 0, -t, 0, 0, t + height, radius);
    occ::intersect(prism, {{3, clip}}, out, out_map);
  }
  occ::synchronize();

  // Element size: h on the back face, `feature` from the base face up.
  gmsh::vectorpair points;
  gmsh::model::getEntities(points, 0);
  for (const auto& pt : points) {
    std::vector<double> c;
    gmsh::model::getValue(0, pt.second, {}, c);  // the point's x, y, z
    gmsh::model::mesh::setSize({pt}, c[2] > -0.5 * t ? feature : h);
  }
  gmsh::option::setNumber("Mesh.MeshSizeMax", h);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::option::setNumber("Mesh.ElementOrder", 1);
  gmsh::model::mesh::generate(3);

  std::vector<std::size_t> node_tags;
  std::vector<double> coords, param;
  gmsh::model::mesh::getNodes(node_tags, coords, param);
  std::vector<std::size_t> tet_tags, tet_nodes;
  gmsh::model::mesh::getElementsByType(4, tet_tags, tet_nodes);
  if (tet_tags.empty()) throw std::runtime_error("Gmsh produced no tetrahedra for plate " + p.type);

  std::map<std::size_t, std::size_t> raw_index;
  for (std::size_t i = 0; i < node_tags.size(); ++i) raw_index[node_tags[i]] = i;
  std::map<std::size_t, unsigned int> used;  // gmsh node tag -> deal.II vertex
  std::vector<Point<3>> vertices;
  std::vector<CellData<3>> cells(tet_tags.size(), CellData<3>(4));
  for (std::size_t e = 0; e < tet_tags.size(); ++e) {
    for (unsigned int v = 0; v < 4; ++v) {
      const std::size_t tag = tet_nodes[4 * e + v];
      auto it = used.find(tag);
      if (it == used.end()) {
        const std::size_t i = raw_index.at(tag);
        vertices.emplace_back(coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]);
        it = used.emplace(tag, static_cast<unsigned int>(vertices.size() - 1)).first;
      }
      cells[e].vertices[v] = it->second;
    }
    // deal.II wants positively oriented tetrahedra (Gmsh's are; swap if one is not).
    const Point<3>& a = vertices[cells[e].vertices[0]];
    const Tensor<1, 3> e1 = vertices[cells[e].vertices[1]] - a;
    const Tensor<1, 3> e2 = vertices[cells[e].vertices[2]] - a;
    const Tensor<1, 3> e3 = vertices[cells[e].vertices[3]] - a;
    if (scalar_product(cross_product_3d(e1, e2), e3) < 0.0)
      std::swap(cells[e].vertices[1], cells[e].vertices[2]);
  }
  tria.create_triangulation(vertices, cells, SubCellData());
}

// Gmsh reports errors by exceptions that are not all std::exception: name the plate.
void build_gmsh_mesh(const PlateMeshSpec& s, const dem::PlateRelief& relief,
                     Triangulation<3>& tria) {
  try {
    build_gmsh_mesh_unguarded(s, relief, tria);
  } catch (const std::exception& e) {
    throw std::runtime_error("meshing plate " + s.plate.type + " with Gmsh failed: " + e.what());
  } catch (...) {
    throw std::runtime_error("meshing plate " + s.plate.type + " with Gmsh failed");
  }
}

void read_mesh_file(const PlateMeshSpec& s, Triangulation<3>& tria) {
  {
    std::ifstream probe(s.mesh_file);
    if (!probe) throw std::runtime_error("plate mesh file '" + s.mesh_file + "': cannot open file");
  }
  // deal.II's own reader (MSH 2.2 and 4.1 ASCII): the physical tag of a boundary face becomes
  // its boundary id; untagged boundary faces get 0 (the rim).
  try {
    std::ifstream in(s.mesh_file);
    GridIn<3> grid_in;
    grid_in.attach_triangulation(tria);
    grid_in.read_msh(in);
  } catch (const dealii::ExceptionBase& e) {
    // deal.II's text spans many lines (condition, file, stack trace): keep its message only.
    std::ostringstream info;
    e.print_info(info);
    std::string msg;
    for (const char c : info.str()) {
      const bool space = std::isspace(static_cast<unsigned char>(c)) != 0;
      if (space && (msg.empty() || msg.back() == ' ')) continue;
      msg += space ? ' ' : c;
    }
    while (!msg.empty() && msg.back() == ' ') msg.pop_back();
    if (msg.empty()) msg = e.get_exc_name();
    throw std::runtime_error("plate mesh file '" + s.mesh_file +
                             "' does not load as a Gmsh volume mesh: " + msg);
  } catch (const std::exception& e) {
    throw std::runtime_error("plate mesh file '" + s.mesh_file +
                             "' does not load as a Gmsh volume mesh: " + e.what());
  } catch (...) {
    throw std::runtime_error("plate mesh file '" + s.mesh_file +
                             "' does not load as a Gmsh volume mesh");
  }
  if (tria.n_active_cells() == 0)
    throw std::runtime_error("plate mesh file '" + s.mesh_file + "' holds no volume cells");
  if (tria.is_mixed_mesh())
    throw std::runtime_error("plate mesh file '" + s.mesh_file +
                             "' mixes cell types; use only tetrahedra or only hexahedra");
}

// Boundary ids by position for the generated meshes: the back face z = -thickness, the rim
// (faces on the cylinder r = R below the base face) and the particle-facing rest (base face,
// rib tops and sides, tooth flanks, and the projections' ends on the disc edge, which
// dem::make_plate also includes).
void classify_boundary(Triangulation<3>& tria, double radius, double thickness, double tol) {
  for (const auto& cell : tria.active_cell_iterators())
    for (const auto f : cell->face_indices()) {
      if (!cell->face(f)->at_boundary()) continue;
      const auto face = cell->face(f);
      bool back = true, rim = true;
      for (unsigned int v = 0; v < face->n_vertices(); ++v) {
        const Point<3>& x = face->vertex(v);
        if (std::fabs(x[2] + thickness) > tol) back = false;
        if (std::hypot(x[0], x[1]) < radius * (1.0 - 1e-6) - tol || x[2] > tol) rim = false;
      }
      face->set_boundary_id(back ? kBackId : rim ? kRimId : kParticleId);
    }
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Materials and specs

bool ElasticMaterial::rigid() const {
  return std::isinf(youngs_modulus) && youngs_modulus > 0.0;
}

ElasticMaterial ElasticMaterial::named(const std::string& name) {
  ElasticMaterial m;
  m.name = name;
  if (name == "rigid") {
    m.youngs_modulus = std::numeric_limits<double>::infinity();
  } else if (name == "steel") {
    m.youngs_modulus = 200e9, m.poisson_ratio = 0.3, m.density = 7850.0;
  } else if (name == "aluminium") {
    m.youngs_modulus = 70e9, m.poisson_ratio = 0.33, m.density = 2700.0;
  } else if (name == "gypsum") {  // printed gypsum, Kittu Ch. 5
    m.youngs_modulus = 2900e6, m.poisson_ratio = 0.27, m.density = 1600.0;
  } else if (name == "photopolymer") {
    m.youngs_modulus = 2000e6, m.poisson_ratio = 0.39, m.density = 1200.0;  // Kittu Ch. 5; E assumed
  } else {
    throw std::invalid_argument("material '" + name +
                                "' is unknown; allowed: rigid, steel, aluminium, gypsum, "
                                "photopolymer");
  }
  return m;
}

void ElasticMaterial::validate(const std::string& where) const {
  if (!(youngs_modulus > 0.0))  // also catches NaN
    bad(where, "material '" + name + "' Young's modulus = " + num(youngs_modulus) +
                   " Pa must be > 0 (infinity: rigid)");
  if (!(poisson_ratio > -1.0 && poisson_ratio < 0.5))
    bad(where,
        "material '" + name + "' Poisson ratio = " + num(poisson_ratio) + " must be in (-1, 0.5)");
  if (!(density > 0.0) || !std::isfinite(density))
    bad(where, "material '" + name + "' density = " + num(density) + " kg/m3 must be > 0");
}

void PlateMeshSpec::validate(const std::string& where) const {
  if (!(thickness > 0.0) || !std::isfinite(thickness))
    bad(where, "thickness = " + num(thickness) + " m must be finite and > 0");
  if (layers < 1)
    bad(where, "layers = " + std::to_string(layers) +
                   " must be >= 1 (elements through the "
                   "thickness)");
  if (degree != 1 && degree != 2)
    bad(where, "degree = " + std::to_string(degree) + " must be 1 or 2");
  if (!(cell_size >= 0.0) || !std::isfinite(cell_size))
    bad(where, "cell_size = " + num(cell_size) + " m must be finite and >= 0 (0: automatic)");
  if (mesh_file.empty()) {
    dem::PlateRelief::Body body = dem::PlateRelief::Body::none;
    try {
      body = dem::plate_relief(plate).body;
    } catch (const dem::InputError& e) {
      bad(where, e.what());
    }
    if (body == dem::PlateRelief::Body::none)
      bad(where, "plate type " + plate.type +
                     " has no generated FE mesh; give mesh_file (a Gmsh .msh volume "
                     "mesh in the plate frame)");
  }
}

double kirchhoff_clamped_deflection(double q, double a, double h, double E, double nu) {
  const double D = E * h * h * h / (12.0 * (1.0 - nu * nu));  // flexural rigidity
  return q * a * a * a * a / (64.0 * D);  // Timoshenko & Woinowsky-Krieger, Sec. 15, Eq. (62)
}

double kirchhoff_simply_supported_deflection(double q, double a, double h, double E, double nu) {
  // Timoshenko & Woinowsky-Krieger, Sec. 16, Eq. (69): (5 + nu) / (1 + nu) x the clamped value
  return (5.0 + nu) / (1.0 + nu) * kirchhoff_clamped_deflection(q, a, h, E, nu);
}

// ------------------------------------------------------------------------------------------
// The plate

struct ElasticPlate::Impl {
  PlateMeshSpec spec;
  ElasticMaterial material;
  PlateSupport support;
  std::string where;
  double lambda = 0.0, mu = 0.0;  // Lame parameters
  bool simplex = false;

  Triangulation<3> tria;
  std::unique_ptr<FiniteElement<3>> fe;
  std::unique_ptr<Mapping<3>> mapping;
  std::unique_ptr<Quadrature<3>> quadrature;
  std::unique_ptr<Quadrature<2>> face_quadrature;
  DoFHandler<3> dof_handler;
  std::vector<Point<3>> support_points;  // of every DoF (plate frame)
  std::vector<unsigned int> component;   // displacement component of every DoF
  AffineConstraints<double> constraints;

  SparsityPattern pattern;
  SparseMatrix<double> stiffness;           // K without supports: reactions, energy
  PETScWrappers::SparseMatrix constrained;  // K with the supports: factorised once
  KSP ksp = nullptr;
  Vec rhs = nullptr, solution = nullptr;

  dem::TriangleMesh surface;
  std::vector<std::array<types::global_dof_index, 3>> surface_dofs;  // vertex k -> u_x,y,z
  std::vector<dem::Vec3> surface_u;
  Vector<double> u, f, residual;
  PlateSolveInfo info;

  ~Impl() {
    if (ksp) KSPDestroy(&ksp);
    if (rhs) VecDestroy(&rhs);
    if (solution) VecDestroy(&solution);
  }

  void make_mesh();
  void setup_system();
  void assemble_system();
  void factorise();
  void extract_surface();
  // surface_u from u.
  void update_surface_u() {
    for (std::size_t k = 0; k < surface_dofs.size(); ++k)
      surface_u[k] = {u[surface_dofs[k][0]], u[surface_dofs[k][1]], u[surface_dofs[k][2]]};
  }
  const PlateSolveInfo& solve_loads();
};

void ElasticPlate::Impl::make_mesh() {
  const double radius = 0.5 * spec.plate.diameter;
  const double tol = kGeomTolRelative * spec.plate.diameter;
  if (!spec.mesh_file.empty()) {
    read_mesh_file(spec, tria);
  } else if (const dem::PlateRelief relief = dem::plate_relief(spec.plate);
             relief.body == dem::PlateRelief::Body::flat) {
    build_flat_hex_mesh(spec, tria);
    classify_boundary(tria, radius, spec.thickness, tol);
  } else {
    build_gmsh_mesh(spec, relief, tria);
    classify_boundary(tria, radius, spec.thickness, tol);
  }
  simplex = tria.all_reference_cells_are_simplex();
}

void ElasticPlate::Impl::setup_system() {
  const unsigned int p = static_cast<unsigned int>(spec.degree);
  // Linear (iso-parametric in the vertices) mapping: planar faces, so the surface triangles
  // are the FE faces exactly, and rigid motions lie in the discrete space (exact balance).
  if (simplex) {
    fe = std::make_unique<FESystem<3>>(FE_SimplexP<3>(p), 3);
    mapping = std::make_unique<MappingFE<3>>(FE_SimplexP<3>(1));
    quadrature = std::make_unique<QGaussSimplex<3>>(p + 1);
    face_quadrature = std::make_unique<QGaussSimplex<2>>(p + 1);
  } else {
    fe = std::make_unique<FESystem<3>>(FE_Q<3>(p), 3);
    mapping = std::make_unique<MappingQ<3>>(1);
    quadrature = std::make_unique<QGauss<3>>(p + 1);
    face_quadrature = std::make_unique<QGauss<2>>(p + 1);
  }
  dof_handler.reinit(tria);
  dof_handler.distribute_dofs(*fe);
  support_points.resize(dof_handler.n_dofs());
  DoFTools::map_dofs_to_support_points(*mapping, dof_handler, support_points);
  component.assign(dof_handler.n_dofs(), 0);
  {
    std::vector<types::global_dof_index> dofs(fe->n_dofs_per_cell());
    for (const auto& cell : dof_handler.active_cell_iterators()) {
      cell->get_dof_indices(dofs);
      for (unsigned int i = 0; i < dofs.size(); ++i)
        component[dofs[i]] = fe->system_to_component_index(i).first;
    }
  }

  constraints.clear();
  const double tol = kGeomTolRelative * spec.plate.diameter;
  switch (support) {
    case PlateSupport::back_face_fixed:
      VectorTools::interpolate_boundary_values(*mapping, dof_handler, kBackId,
                                               Functions::ZeroFunction<3>(3), constraints);
      break;
    case PlateSupport::clamped_rim:
      VectorTools::interpolate_boundary_values(*mapping, dof_handler, kRimId,
                                               Functions::ZeroFunction<3>(3), constraints);
      break;
    case PlateSupport::simple_rim: {
      // u_z = 0 at every DoF on the lower rim circle (r = R, z = -thickness). The in-plane
      // rigid modes are removed by u_x = u_y = 0 at the DoF nearest the back-face centre and
      // u_y = 0 at the DoF nearest (R, 0, -thickness): three constraints for three modes,
      // statically determinate, so they carry no load and do not restrain bending.
      const double radius = 0.5 * spec.plate.diameter;
      std::vector<types::global_dof_index> cell_dofs(fe->n_dofs_per_cell());
      std::vector<bool> seen(dof_handler.n_dofs(), false);
      types::global_dof_index centre = numbers::invalid_dof_index, edge = centre;
      double d_centre = std::numeric_limits<double>::infinity(), d_edge = d_centre;
      const Point<3> pc(0, 0, -spec.thickness), pe(radius, 0, -spec.thickness);
      for (const auto& cell : dof_handler.active_cell_iterators()) {
        cell->get_dof_indices(cell_dofs);
        for (unsigned int i = 0; i < cell_dofs.size(); ++i) {
          const types::global_dof_index d = cell_dofs[i];
          if (seen[d]) continue;
          seen[d] = true;
          const Point<3>& x = support_points[d];
          const unsigned int c = fe->system_to_component_index(i).first;
          if (c == 2 && std::fabs(x[2] + spec.thickness) < tol &&
              std::hypot(x[0], x[1]) > radius * (1.0 - 1e-6) - tol)
            constraints.add_line(d);
          if (c == 0 && x.distance(pc) < d_centre) d_centre = x.distance(pc), centre = d;
          if (c == 0 && x.distance(pe) < d_edge) d_edge = x.distance(pe), edge = d;
        }
      }
      // The y component sits next to the x component in every FESystem<3>(FE, 3) vertex /
      // support point (same point, consecutive DoF numbers within the node); find it.
      auto partner = [&](types::global_dof_index dx, unsigned int comp) {
        for (const auto& cell : dof_handler.active_cell_iterators()) {
          cell->get_dof_indices(cell_dofs);
          for (unsigned int i = 0; i < cell_dofs.size(); ++i)
            if (cell_dofs[i] == dx)
              for (unsigned int j = 0; j < cell_dofs.size(); ++j)
                if (fe->system_to_component_index(j).first == comp &&
                    support_points[cell_dofs[j]].distance(support_points[dx]) < tol)
                  return cell_dofs[j];
        }
        return numbers::invalid_dof_index;
      };
      constraints.add_line(centre);
      constraints.add_line(partner(centre, 1));
      constraints.add_line(partner(edge, 1));
      break;
    }
  }
  constraints.close();
  if (constraints.n_constraints() == 0)
    throw std::runtime_error(where +
                             ": the support found no DoFs to constrain (mesh without "
                             "the support's boundary faces?)");

  // One pattern for both matrices: the full coupling (the constrained matrix only zeroes
  // rows and columns of the homogeneous constraints).
  DynamicSparsityPattern dsp(dof_handler.n_dofs());
  DoFTools::make_sparsity_pattern(dof_handler, dsp);
  pattern.copy_from(dsp);
  stiffness.reinit(pattern);
  constrained.reinit(pattern);
  u.reinit(dof_handler.n_dofs());
  f.reinit(dof_handler.n_dofs());
  residual.reinit(dof_handler.n_dofs());
}

// Small-strain isotropic elasticity: a(u, v) = int lambda div u div v + 2 mu eps(u) : eps(v).
void ElasticPlate::Impl::assemble_system() {
  FEValues<3> fv(*mapping, *fe, *quadrature, update_gradients | update_JxW_values);
  const FEValuesExtractors::Vector disp(0);
  const unsigned int n = fe->n_dofs_per_cell();
  FullMatrix<double> ke(n, n);
  std::vector<types::global_dof_index> dofs(n);
  std::vector<SymmetricTensor<2, 3>> eps(n);
  std::vector<double> div(n);
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    fv.reinit(cell);
    ke = 0.0;
    for (unsigned int q = 0; q < fv.n_quadrature_points; ++q) {
      for (unsigned int i = 0; i < n; ++i) {
        eps[i] = fv[disp].symmetric_gradient(i, q);
        div[i] = trace(eps[i]);
      }
      const double w = fv.JxW(q);
      for (unsigned int i = 0; i < n; ++i)
        for (unsigned int j = 0; j <= i; ++j)
          ke(i, j) += (lambda * div[i] * div[j] + 2.0 * mu * (eps[i] * eps[j])) * w;
    }
    for (unsigned int i = 0; i < n; ++i)
      for (unsigned int j = i + 1; j < n; ++j) ke(i, j) = ke(j, i);
    cell->get_dof_indices(dofs);
    stiffness.add(dofs, ke);
    constraints.distribute_local_to_global(ke, dofs, constrained);
  }
  constrained.compress(VectorOperation::add);
}

// Sparse direct solver, set up and factorised once: KSPPREONLY + MUMPS (PETSc's own LU
// where PETSc has no MUMPS).
void ElasticPlate::Impl::factorise() {
  petsc_check(KSPCreate(PETSC_COMM_SELF, &ksp), "KSPCreate");
  petsc_check(KSPSetOperators(ksp, constrained.petsc_matrix(), constrained.petsc_matrix()),
              "KSPSetOperators");
  petsc_check(KSPSetType(ksp, KSPPREONLY), "KSPSetType");
  PC pc;
  petsc_check(KSPGetPC(ksp, &pc), "KSPGetPC");
#ifdef PETSC_HAVE_MUMPS
  // K is symmetric positive definite once the supports remove the rigid modes: MUMPS's
  // symmetric factorisation (LDL^T) costs about 30 % less than its LU on these plates.
  petsc_check(MatSetOption(constrained.petsc_matrix(), MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption");
  petsc_check(PCSetType(pc, PCCHOLESKY), "PCSetType");
  petsc_check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
#else
  petsc_check(PCSetType(pc, PCLU), "PCSetType");
  petsc_check(PCFactorSetMatSolverType(pc, MATSOLVERPETSC), "PCFactorSetMatSolverType");
#endif
  // PETSC_OPTIONS (e.g. "-pc_factor_mat_solver_type petsc -pc_type lu") may override the choice.
  petsc_check(KSPSetFromOptions(ksp), "KSPSetFromOptions");
  petsc_check(KSPSetUp(ksp), "KSPSetUp");  // symbolic + numeric factorisation
  const PetscInt n = static_cast<PetscInt>(dof_handler.n_dofs());
  petsc_check(VecCreateSeq(PETSC_COMM_SELF, n, &rhs), "VecCreateSeq");
  petsc_check(VecDuplicate(rhs, &solution), "VecDuplicate");
}

// Particle-facing boundary faces as triangles wound out of the body; surface vertex k is
// an FE mesh vertex whose three vertex DoFs are kept.
void ElasticPlate::Impl::extract_surface() {
  std::map<unsigned int, std::uint32_t> index;  // triangulation vertex -> surface vertex
  auto vertex_of = [&](const DoFHandler<3>::active_cell_iterator& cell, unsigned int f,
                       unsigned int v) {
    const auto face = cell->face(f);
    const unsigned int g = face->vertex_index(v);
    auto it = index.find(g);
    if (it != index.end()) return it->second;
    const Point<3>& x = face->vertex(v);
    const auto k = static_cast<std::uint32_t>(surface.vertices.size());
    surface.vertices.push_back({x[0], x[1], x[2]});
    surface_dofs.push_back(
        {face->vertex_dof_index(v, 0), face->vertex_dof_index(v, 1), face->vertex_dof_index(v, 2)});
    index.emplace(g, k);
    return k;
  };
  for (const auto& cell : dof_handler.active_cell_iterators())
    for (const auto f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary() || face->boundary_id() != kParticleId) continue;
      const Point<3> centre = face->center(), inside = cell->center();
      std::array<std::array<std::uint32_t, 3>, 2> tris;
      std::size_t n_tris = 1;
      if (face->n_vertices() == 4) {  // deal.II quad order: 0 1 / 2 3 (cycle 0 1 3 2)
        const std::uint32_t a = vertex_of(cell, f, 0), b = vertex_of(cell, f, 1),
                            c = vertex_of(cell, f, 2), d = vertex_of(cell, f, 3);
        tris[0] = {a, b, d};
        tris[1] = {a, d, c};
        n_tris = 2;
      } else {
        tris[0] = {vertex_of(cell, f, 0), vertex_of(cell, f, 1), vertex_of(cell, f, 2)};
      }
      const dem::Vec3 out{centre[0] - inside[0], centre[1] - inside[1], centre[2] - inside[2]};
      for (std::size_t k = 0; k < n_tris; ++k) {
        auto& t = tris[k];
        const dem::Vec3 n = dem::cross(surface.vertices[t[1]] - surface.vertices[t[0]],
                                       surface.vertices[t[2]] - surface.vertices[t[0]]);
        if (dem::dot(n, out) < 0.0) std::swap(t[1], t[2]);
        surface.triangles.push_back(t);
      }
    }
  surface_u.assign(surface.vertices.size(), dem::Vec3{});
}

// Solves K u = f for the load vector in `f`; reactions from the unconstrained residual.
const PlateSolveInfo& ElasticPlate::Impl::solve_loads() {
  PlateSolveInfo s;
  const std::size_t n = dof_handler.n_dofs();
  auto add_moment = [&](dem::Vec3& m, std::size_t i, double value) {
    const Point<3>& x = support_points[i];
    dem::Vec3 force;
    (component[i] == 0 ? force.x : component[i] == 1 ? force.y : force.z) = value;
    m += dem::cross({x[0], x[1], x[2]}, force);
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (f[i] == 0.0) continue;
    (component[i] == 0   ? s.applied_force.x
     : component[i] == 1 ? s.applied_force.y
                         : s.applied_force.z) += f[i];
    add_moment(s.applied_moment, i, f[i]);
  }

  // Right-hand side of the condensed system: the loads on the free DoFs (constraints are
  // homogeneous, so nothing else enters).
  auto petsc_solve = [&](const Vector<double>& b, Vector<double>& x) {
    PetscScalar* a;
    petsc_check(VecGetArray(rhs, &a), "VecGetArray");
    for (std::size_t i = 0; i < n; ++i) a[i] = constraints.is_constrained(i) ? 0.0 : b[i];
    petsc_check(VecRestoreArray(rhs, &a), "VecRestoreArray");
    petsc_check(KSPSolve(ksp, rhs, solution), "KSPSolve");
    const PetscScalar* c;
    petsc_check(VecGetArrayRead(solution, &c), "VecGetArrayRead");
    for (std::size_t i = 0; i < n; ++i) x[i] = c[i];
    petsc_check(VecRestoreArrayRead(solution, &c), "VecRestoreArrayRead");
    constraints.distribute(x);
  };
  auto free_residual = [&]() {
    stiffness.vmult(residual, u);
    residual -= f;
    double r2 = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      if (!constraints.is_constrained(i)) r2 += residual[i] * residual[i];
    return std::sqrt(r2);
  };
  petsc_solve(f, u);
  const double f_norm = f.l2_norm();
  double r = free_residual();
  // One step of iterative refinement with the same factors when round-off in the direct
  // solve left more than 1e-13 |f| on the free DoFs (it tightens the reaction balance).
  if (f_norm > 0.0 && r > 1e-13 * f_norm) {
    Vector<double> correction(n), minus_r(residual);
    minus_r *= -1.0;
    petsc_solve(minus_r, correction);
    u += correction;
    r = free_residual();
    s.refined = true;
  }
  s.residual = f_norm > 0.0 ? r / f_norm : 0.0;
  // Support reactions R = K u - f on the constrained DoFs (K u = f + R there).
  for (std::size_t i = 0; i < n; ++i) {
    if (!constraints.is_constrained(i)) continue;
    (component[i] == 0   ? s.reaction_force.x
     : component[i] == 1 ? s.reaction_force.y
                         : s.reaction_force.z) += residual[i];
    add_moment(s.reaction_moment, i, residual[i]);
  }
  // 0.5 u . K u, with K u = residual + f (the residual is that of the final u).
  s.strain_energy = 0.5 * (u * residual + u * f);
  update_surface_u();
  info = s;
  return info;
}

// Checks the input and initialises PETSc before any PETSc object (the matrix in Impl) exists.
static void prepare(const PlateMeshSpec& spec, const ElasticMaterial& material,
                    const std::string& where) {
  spec.validate(where);
  material.validate(where);
  if (material.rigid())
    bad(where, "material '" + material.name + "' is rigid: no FE body is built for it");
  ensure_petsc();
}

ElasticPlate::ElasticPlate(const PlateMeshSpec& spec, const ElasticMaterial& material,
                           PlateSupport support, const std::string& where)
    : impl_((prepare(spec, material, where), std::make_unique<Impl>())) {
  Impl& m = *impl_;
  m.spec = spec;
  m.material = material;
  m.support = support;
  m.where = where;
  const double E = material.youngs_modulus, nu = material.poisson_ratio;
  m.lambda = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));  // Lame's first parameter
  m.mu = E / (2.0 * (1.0 + nu));                        // shear modulus
  m.make_mesh();
  m.setup_system();
  m.assemble_system();
  m.factorise();
  m.extract_surface();
}

ElasticPlate::~ElasticPlate() = default;

const dem::TriangleMesh& ElasticPlate::surface() const {
  return impl_->surface;
}
std::size_t ElasticPlate::n_dofs() const {
  return impl_->dof_handler.n_dofs();
}
std::size_t ElasticPlate::n_cells() const {
  return impl_->tria.n_active_cells();
}
const std::vector<dem::Vec3>& ElasticPlate::surface_displacements() const {
  return impl_->surface_u;
}
const PlateSolveInfo& ElasticPlate::last_solve() const {
  return impl_->info;
}

const PlateSolveInfo& ElasticPlate::solve(const std::vector<dem::Vec3>& vertex_forces) {
  Impl& m = *impl_;
  if (vertex_forces.size() != m.surface_dofs.size())
    throw std::invalid_argument(m.where + ": solve() got " + std::to_string(vertex_forces.size()) +
                                " vertex forces for " + std::to_string(m.surface_dofs.size()) +
                                " surface vertices");
  // A vertex DoF's shape function is 1 at its vertex and 0 at the other nodes (Q1, Q2, P1,
  // P2), so a force on the three vertex DoFs is the exact point load there.
  m.f = 0.0;
  for (std::size_t k = 0; k < vertex_forces.size(); ++k)
    for (int c = 0; c < 3; ++c)
      m.f[m.surface_dofs[k][static_cast<std::size_t>(c)]] += vertex_forces[k][c];
  return m.solve_loads();
}

const PlateSolveInfo& ElasticPlate::solve_uniform_pressure(double p) {
  Impl& m = *impl_;
  // Consistent nodal loads f_i = int_{z=0} phi_i . (-p e_z) dA over the flat base face.
  FEFaceValues<3> fv(*m.mapping, *m.fe, *m.face_quadrature,
                     update_values | update_JxW_values | update_normal_vectors);
  const FEValuesExtractors::Vector disp(0);
  const unsigned int n = m.fe->n_dofs_per_cell();
  std::vector<types::global_dof_index> dofs(n);
  const double tol = kGeomTolRelative * m.spec.plate.diameter;
  m.f = 0.0;
  for (const auto& cell : m.dof_handler.active_cell_iterators())
    for (const auto f : cell->face_indices()) {
      const auto face = cell->face(f);
      if (!face->at_boundary() || face->boundary_id() != kParticleId) continue;
      bool flat = true;
      for (unsigned int v = 0; v < face->n_vertices(); ++v)
        if (std::fabs(face->vertex(v)[2]) > tol) flat = false;
      if (!flat) continue;
      fv.reinit(cell, f);
      cell->get_dof_indices(dofs);
      for (unsigned int q = 0; q < fv.n_quadrature_points; ++q)
        for (unsigned int i = 0; i < n; ++i)
          m.f[dofs[i]] += -p * fv[disp].value(i, q)[2] * fv.JxW(q);
    }
  return m.solve_loads();
}

namespace {
constexpr std::size_t kInfoValues = 15;  // PlateSolveInfo as doubles
}  // namespace

std::vector<double> ElasticPlate::solution_state() const {
  const Impl& m = *impl_;
  std::vector<double> out(m.u.begin(), m.u.end());
  const PlateSolveInfo& s = m.info;
  for (const dem::Vec3* v : {&s.applied_force, &s.applied_moment, &s.reaction_force, &s.reaction_moment})
    out.insert(out.end(), {v->x, v->y, v->z});
  out.insert(out.end(), {s.strain_energy, s.residual, s.refined ? 1.0 : 0.0});
  return out;
}

void ElasticPlate::set_solution_state(const std::vector<double>& state) {
  Impl& m = *impl_;
  const std::size_t n = m.u.size();
  if (state.size() != n + kInfoValues)
    throw std::invalid_argument(m.where + ": a solution state of " + std::to_string(state.size()) +
                                " values for " + std::to_string(n) + " DoFs");
  std::copy(state.begin(), state.begin() + static_cast<std::ptrdiff_t>(n), m.u.begin());
  const double* in = state.data() + n;
  PlateSolveInfo s;
  for (dem::Vec3* v : {&s.applied_force, &s.applied_moment, &s.reaction_force, &s.reaction_moment}) {
    *v = {in[0], in[1], in[2]};
    in += 3;
  }
  s.strain_energy = in[0];
  s.residual = in[1];
  s.refined = in[2] != 0.0;
  m.info = s;
  m.update_surface_u();
}

dem::Vec3 ElasticPlate::displacement_at(const dem::Vec3& point) const {
  const Impl& m = *impl_;
  const Point<3> p(point.x, point.y, point.z);
  std::pair<DoFHandler<3>::active_cell_iterator, Point<3>> found;
  try {
    found = GridTools::find_active_cell_around_point(*m.mapping, m.dof_handler, p);
  } catch (...) {
    found.first = m.dof_handler.end();
  }
  if (found.first == m.dof_handler.end() ||
      !found.first->reference_cell().contains_point(found.second, 1e-9))
    throw std::out_of_range(m.where + ": point (" + num(point.x) + ", " + num(point.y) + ", " +
                            num(point.z) + ") m is outside the plate body");
  const Quadrature<3> q(std::vector<Point<3>>{found.second});
  FEValues<3> fv(*m.mapping, *m.fe, q, update_values);
  fv.reinit(found.first);
  std::vector<Vector<double>> value(1, Vector<double>(3));
  fv.get_function_values(m.u, value);
  return {value[0][0], value[0][1], value[0][2]};
}

namespace {

// World-frame fields of the plate at DataOut's patch points: the displacement R u, the von
// Mises stress and the world zz stress of R sigma R^T, sigma = lambda tr(eps) I + 2 mu eps.
class WorldFields : public DataPostprocessor<3> {
 public:
  WorldFields(const std::array<double, 9>& R, double lambda, double mu) : R_(R), lambda_(lambda), mu_(mu) {}
  void evaluate_vector_field(const DataPostprocessorInputs::Vector<3>& in,
                             std::vector<Vector<double>>& out) const override {
    for (std::size_t q = 0; q < in.solution_values.size(); ++q) {
      const Vector<double>& u = in.solution_values[q];
      SymmetricTensor<2, 3> eps;
      for (unsigned int i = 0; i < 3; ++i)
        for (unsigned int j = i; j < 3; ++j) eps[i][j] = 0.5 * (in.solution_gradients[q][i][j] + in.solution_gradients[q][j][i]);
      const SymmetricTensor<2, 3> s = lambda_ * trace(eps) * unit_symmetric_tensor<3>() + 2.0 * mu_ * eps;
      const SymmetricTensor<2, 3> dev = deviator(s);
      double zz = 0.0;
      for (unsigned int i = 0; i < 3; ++i)
        for (unsigned int j = 0; j < 3; ++j) zz += R_[6 + i] * s[i][j] * R_[6 + j];
      for (unsigned int r = 0; r < 3; ++r) out[q][r] = R_[3 * r] * u[0] + R_[3 * r + 1] * u[1] + R_[3 * r + 2] * u[2];
      out[q][3] = std::sqrt(1.5 * (dev * dev));  // sqrt(3/2 s_dev : s_dev)
      out[q][4] = zz;
    }
  }
  std::vector<std::string> get_names() const override {
    return {"displacement", "displacement", "displacement", "von_mises", "sigma_zz"};
  }
  std::vector<DataComponentInterpretation::DataComponentInterpretation> get_data_component_interpretation()
      const override {
    std::vector<DataComponentInterpretation::DataComponentInterpretation> k(
        3, DataComponentInterpretation::component_is_part_of_vector);
    k.push_back(DataComponentInterpretation::component_is_scalar);
    k.push_back(DataComponentInterpretation::component_is_scalar);
    return k;
  }
  UpdateFlags get_needed_update_flags() const override { return update_values | update_gradients; }

 private:
  std::array<double, 9> R_;
  double lambda_, mu_;
};

// DataOut whose patches are carried into the world frame, x_w = R x + t.
class WorldDataOut : public DataOut<3> {
 public:
  void carry(const std::array<double, 9>& R, const dem::Vec3& t) {
    moved_ = DataOut<3>::get_patches();
    auto map = [&](double* x) {
      const double a = x[0], b = x[1], c = x[2];
      x[0] = R[0] * a + R[1] * b + R[2] * c + t.x;
      x[1] = R[3] * a + R[4] * b + R[5] * c + t.y;
      x[2] = R[6] * a + R[7] * b + R[8] * c + t.z;
    };
    for (auto& patch : moved_) {
      for (auto& v : patch.vertices) {
        double x[3] = {v[0], v[1], v[2]};
        map(x);
        v = Point<3>(x[0], x[1], x[2]);
      }
      if (patch.points_are_available) {  // the last three rows hold the points' coordinates
        const unsigned int r0 = patch.data.n_rows() - 3;
        for (unsigned int k = 0; k < patch.data.n_cols(); ++k) {
          double x[3] = {patch.data(r0, k), patch.data(r0 + 1, k), patch.data(r0 + 2, k)};
          map(x);
          for (unsigned int d = 0; d < 3; ++d) patch.data(r0 + d, k) = x[d];
        }
      }
    }
  }
  const std::vector<DataOutBase::Patch<3, 3>>& get_patches() const override { return moved_; }

 private:
  std::vector<DataOutBase::Patch<3, 3>> moved_;
};

}  // namespace

void ElasticPlate::write_vtu(const std::string& path, const std::array<double, 9>& R,
                             const dem::Vec3& t) const {
  const Impl& m = *impl_;
  const WorldFields fields(R, m.lambda, m.mu);
  WorldDataOut out;
  out.attach_dof_handler(m.dof_handler);
  out.add_data_vector(m.u, fields);
  out.build_patches(*m.mapping, 1);
  out.carry(R, t);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream file(tmp, std::ios::binary);
    if (!file) throw std::runtime_error("cannot write '" + tmp + "'");
    out.write_vtu(file);
    file.close();
    if (!file) throw std::runtime_error("writing '" + tmp + "' failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "'");
}

}  // namespace fem
