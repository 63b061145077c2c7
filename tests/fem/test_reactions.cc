// Support reactions of the FE plates balance the loads that come in through solve(): the
// check behind "FE reactions equal DEM wall forces to 1e-10". Force and moment (about the
// origin) of the nodal loads and of the support reactions must cancel to 1e-10 of the load.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "fem/elastic_plate.h"

namespace {

using dem::Vec3;

fem::PlateMeshSpec n_plate(double cell, int degree = 2) {
  fem::PlateMeshSpec s;  // D = 63.5 mm, 5 mm thick, two layers
  s.cell_size = cell;
  s.degree = degree;
  return s;
}

// Random loads on 200 random surface vertices: components uniform in [-1, 1] N plus a
// downward mean of 1 N, so that the resultant is not small against the individual loads.
std::vector<Vec3> random_loads(const dem::TriangleMesh& m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<std::size_t> pick(0, m.vertices.size() - 1);
  std::vector<Vec3> f(m.vertices.size());
  for (int k = 0; k < 200; ++k) f[pick(rng)] += Vec3{u(rng), u(rng), u(rng) - 1.0};
  return f;
}

void expect_balance(const fem::PlateSolveInfo& i, const std::vector<Vec3>& f,
                    const dem::TriangleMesh& m) {
  Vec3 F, M;
  for (std::size_t k = 0; k < f.size(); ++k) {
    F += f[k];
    M += dem::cross(m.vertices[k], f[k]);
  }
  // The nodal loads are the given forces, exactly (summation round-off only).
  EXPECT_LT(dem::norm(i.applied_force - F), 1e-13 * dem::norm(F));
  EXPECT_LT(dem::norm(i.applied_moment - M), 1e-13 * dem::norm(M));
  // Reactions balance the loads to 1e-10 relative.
  EXPECT_LT(dem::norm(i.applied_force + i.reaction_force), 1e-10 * dem::norm(F));
  EXPECT_LT(dem::norm(i.applied_moment + i.reaction_moment), 1e-10 * dem::norm(M));
  EXPECT_LT(i.residual, 1e-10);
  EXPECT_GT(i.strain_energy, 0.0);
}

}  // namespace

TEST(Reactions, BalanceRandomPointLoadsForEverySupport) {
  for (const auto support : {fem::PlateSupport::back_face_fixed, fem::PlateSupport::clamped_rim,
                             fem::PlateSupport::simple_rim}) {
    fem::ElasticPlate plate(n_plate(12e-3), fem::ElasticMaterial::named("gypsum"), support);
    const auto f = random_loads(plate.surface(), 7 + static_cast<int>(support));
    expect_balance(plate.solve(f), f, plate.surface());
  }
  // The default mesh (3.2 mm cells) with linear elements, steel.
  fem::ElasticPlate plate(n_plate(0.0, 1), fem::ElasticMaterial::named("steel"),
                          fem::PlateSupport::back_face_fixed);
  const auto f = random_loads(plate.surface(), 11);
  expect_balance(plate.solve(f), f, plate.surface());
}

TEST(Reactions, FactorisationIsReusedAndTheSolveIsLinear) {
  fem::ElasticPlate plate(n_plate(12e-3), fem::ElasticMaterial::named("steel"),
                          fem::PlateSupport::back_face_fixed);
  const auto f = random_loads(plate.surface(), 3);
  plate.solve(f);
  const std::vector<Vec3> u1 = plate.surface_displacements();
  std::vector<Vec3> f2 = f;
  for (auto& v : f2) v *= -2.5;
  const double e1 = plate.last_solve().strain_energy;
  const auto& i2 = plate.solve(f2);
  expect_balance(i2, f2, plate.surface());
  // u(-2.5 f) = -2.5 u(f) and the energy scales with 2.5^2 (round-off only).
  double umax = 0.0, diff = 0.0;
  for (std::size_t k = 0; k < u1.size(); ++k) {
    umax = std::max(umax, dem::norm(u1[k]));
    diff = std::max(diff, dem::norm(plate.surface_displacements()[k] + 2.5 * u1[k]));
  }
  EXPECT_GT(umax, 0.0);
  EXPECT_LT(diff, 1e-10 * umax);
  EXPECT_NEAR(i2.strain_energy / e1, 6.25, 1e-9);
}

TEST(Reactions, UniformPressureOnTheBaseFace) {
  // Back face fixed: the support carries p times the base-face area, the area being the sum
  // of the surface() triangles (the FE faces are those planar polygons exactly).
  fem::ElasticPlate plate(n_plate(12e-3), fem::ElasticMaterial::named("gypsum"),
                          fem::PlateSupport::back_face_fixed);
  const double p = 50e3;  // 50 kPa, the lab's lowest normal stress
  const auto& i = plate.solve_uniform_pressure(p);
  double area = 0.0;
  for (std::size_t t = 0; t < plate.surface().n_triangles(); ++t) area += plate.surface().area(t);
  EXPECT_NEAR(i.reaction_force.z, p * area, 1e-10 * p * area);
  EXPECT_NEAR(i.applied_force.z, -p * area, 1e-10 * p * area);
  EXPECT_LT(std::hypot(i.reaction_force.x, i.reaction_force.y), 1e-10 * p * area);
  // A uniform load on a disc centred on the axis has no moment about the origin (the mesh is
  // symmetric up to round-off).
  EXPECT_LT(dem::norm(i.reaction_moment), 1e-10 * p * area * plate.surface().vertices.size());
  // Far from the rim the plate is under uniaxial compression of a laterally restrained
  // layer: u_z(0) = -p t / M with the P-wave modulus M = lambda + 2 mu (exact for the 1D
  // state). The free rim's disturbance of a layer bonded on one face decays only like
  // exp(-c r / t) with c of order 1, so at 6.35 thicknesses it still leaves about 0.1 %
  // (0.14 % measured, the same on 6 and 12 mm meshes): tolerance 0.5 %.
  const fem::ElasticMaterial g = fem::ElasticMaterial::named("gypsum");
  const double E = g.youngs_modulus, nu = g.poisson_ratio;
  const double M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu));
  const double uz = plate.displacement_at({0.0, 0.0, 0.0}).z;
  EXPECT_NEAR(uz, -p * 5e-3 / M, 5e-3 * p * 5e-3 / M);
}

// A plate that did not solve takes over another plate's result (what a distributed run does
// for the plate another rank solved): every query then answers as on the plate that solved.
TEST(Reactions, SolutionStateHandsTheResultOver) {
  const auto spec = n_plate(12e-3);
  const auto material = fem::ElasticMaterial::named("gypsum");
  fem::ElasticPlate solver(spec, material, fem::PlateSupport::back_face_fixed);
  fem::ElasticPlate other(spec, material, fem::PlateSupport::back_face_fixed);
  const auto f = random_loads(solver.surface(), 5);
  const fem::PlateSolveInfo& i = solver.solve(f);
  other.set_solution_state(solver.solution_state());
  const fem::PlateSolveInfo& o = other.last_solve();
  EXPECT_EQ(o.strain_energy, i.strain_energy);
  EXPECT_EQ(o.residual, i.residual);
  EXPECT_EQ(o.refined, i.refined);
  for (const auto& [a, b] : {std::pair{o.applied_force, i.applied_force}, {o.applied_moment, i.applied_moment},
                             {o.reaction_force, i.reaction_force}, {o.reaction_moment, i.reaction_moment}}) {
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.y, b.y);
    EXPECT_EQ(a.z, b.z);
  }
  ASSERT_EQ(other.surface_displacements().size(), solver.surface_displacements().size());
  double umax = 0.0;
  for (std::size_t k = 0; k < solver.surface_displacements().size(); ++k) {
    EXPECT_EQ(other.surface_displacements()[k].x, solver.surface_displacements()[k].x);
    EXPECT_EQ(other.surface_displacements()[k].y, solver.surface_displacements()[k].y);
    EXPECT_EQ(other.surface_displacements()[k].z, solver.surface_displacements()[k].z);
    umax = std::max(umax, dem::norm(solver.surface_displacements()[k]));
  }
  EXPECT_GT(umax, 0.0);
  const Vec3 inside{0.01, -0.005, -0.0025};  // mid-thickness, off centre
  EXPECT_EQ(dem::norm(other.displacement_at(inside) - solver.displacement_at(inside)), 0.0);
  // A state of another size is refused, naming the sizes.
  std::vector<double> wrong = solver.solution_state();
  wrong.pop_back();
  EXPECT_THROW(other.set_solution_state(wrong), std::invalid_argument);
}
