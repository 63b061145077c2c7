// Walls: triangle-mesh contacts against the analytic plane, wall loads, a settled bed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "dem/simulation.h"
#include "dem/time_step.h"

using namespace dem;

namespace {

constexpr double kPi = 3.14159265358979323846;

Material steel(double mu) { return {"steel", 200e9, 0.3, 7800, 0.6, mu}; }

// Flat square grid of n x n cells (2 triangles each) of size h in the plane z = 0.
TriangleMesh flat_grid(int n, double h, double x0, double y0) {
  std::vector<std::array<Vec3, 3>> soup;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Vec3 a{x0 + i * h, y0 + j * h, 0}, b{x0 + (i + 1) * h, y0 + j * h, 0},
          c{x0 + (i + 1) * h, y0 + (j + 1) * h, 0}, d{x0 + i * h, y0 + (j + 1) * h, 0};
      soup.push_back({a, b, c});
      soup.push_back({a, c, d});
    }
  return TriangleMesh::from_soup(soup, 1e-12);
}

Simulation single_sphere(const Vec3& pos, const Vec3& v, const Vec3& w, double r, double dt) {
  MaterialTable mt;
  mt.add(steel(0.3));
  ParticleData p;
  p.add(0, pos, r, 7800, 0, v, w);
  SimulationSettings s;
  s.dt = dt;
  s.skin = 0.2 * r;
  return Simulation(std::move(p), std::move(mt), s);
}

}  // namespace

// A sphere rolling across the edges and vertices of a flat triangulated mesh feels the same
// normal force as on the analytic plane, step by step, with no impulse at the edges.
TEST(MeshWall, RollingAcrossEdgesMatchesPlane) {
  const double r = 1e-3, h = 2e-3, dt = 1e-7;
  const double m = 7800 * 4.0 / 3.0 * kPi * r * r * r, weight = m * 9.81;
  const double e_star = 200e9 / (2 * (1 - 0.09));
  const double delta_eq = std::pow(3 * weight / (4 * e_star * std::sqrt(r)), 2.0 / 3.0);  // Hertz
  const Vec3 start{0.3e-3, 0.7e-3, r - delta_eq};
  const Vec3 v{0.40, 0.15, 0};
  const Vec3 w{-v.y / r, v.x / r, 0};  // rolling without slip on z = 0
  Simulation plane = single_sphere(start, v, w, r, dt);
  Simulation mesh = single_sphere(start, v, w, r, dt);
  plane.add_wall(std::make_unique<PlaneWall>("plane", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  mesh.add_wall(std::make_unique<MeshWall>("mesh", 0, flat_grid(12, h, -2e-3, -2e-3)));
  double worst_rel = 0.0, worst_impulse = 0.0, worst_ft = 0.0;
  for (int s = 0; s < 40000; ++s) {  // 4 ms: about 1.7 mm travelled, many edges crossed
    plane.step();
    mesh.step();
    const double fp = -plane.wall(0).force().z, fm = -mesh.wall(0).force().z;
    worst_rel = std::max(worst_rel, std::fabs(fm - fp) / fp);
    worst_impulse = std::max(worst_impulse, std::fabs(fm - weight) / weight);
    const Vec3 fw = mesh.wall(0).force();
    worst_ft = std::max(worst_ft, std::hypot(fw.x, fw.y) / weight);
    ASSERT_EQ(mesh.statistics().wall_contacts, 1u) << "step " << s;
  }
  EXPECT_LT(worst_rel, 1e-9);
  std::printf("[ measured ] mesh vs plane: |dF_n|/F_n <= %.2e, |F_n - mg|/mg <= %.2e, |F_t|/mg <= %.2e\n",
              worst_rel, worst_impulse, worst_ft);
  EXPECT_LT(worst_impulse, 1e-3);
  EXPECT_LT(worst_ft, 1e-3);
  EXPECT_GT(mesh.particles().x[0] - start.x, 1.5e-3);
}

// A sphere resting exactly on the edge shared by two coplanar triangles, and on a vertex
// shared by six, gets the plane force once.
TEST(MeshWall, SharedEdgeAndVertexCountedOnce) {
  const double r = 1e-3, dt = 1e-8;
  const TriangleMesh grid = flat_grid(4, 2e-3, -4e-3, -4e-3);
  for (const Vec3 at : {Vec3{1e-3, 0, 0}, Vec3{0, 0, 0}, Vec3{1e-3, 1e-3, 0}, Vec3{0.3e-3, 1.1e-3, 0}}) {
    Simulation plane = single_sphere(at + Vec3{0, 0, r - 1e-6}, {}, {}, r, dt);
    Simulation mesh = single_sphere(at + Vec3{0, 0, r - 1e-6}, {}, {}, r, dt);
    plane.add_wall(std::make_unique<PlaneWall>("plane", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
    mesh.add_wall(std::make_unique<MeshWall>("mesh", 0, grid));
    plane.setup();
    mesh.setup();
    const double fp = plane.wall(0).force().z;
    EXPECT_LT(fp, 0.0);
    EXPECT_NEAR(mesh.wall(0).force().z, fp, 1e-12 * std::fabs(fp)) << at.x << " " << at.y;
    EXPECT_EQ(mesh.statistics().wall_contacts, 1u);
  }
}

// New vertex positions for a mesh of another vertex count are refused with both counts, by
// set_vertices and by swap_vertices (which then leaves both sides as they were).
TEST(MeshWall, VerticesOfAnotherCountAreRefused) {
  const TriangleMesh grid = flat_grid(2, 2e-3, 0, 0);  // 3 x 3 vertices
  MeshWall wall("mesh", 0, grid);
  std::vector<Vec3> pos(grid.vertices.size() - 1), vel(grid.vertices.size() - 1);
  try {
    wall.set_vertices(pos, vel);
    FAIL() << "set_vertices accepted 8 positions for 9 vertices";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("set_vertices: 8 positions and 8 velocities for a mesh of 9 vertices"),
              std::string::npos)
        << e.what();
  }
  pos.push_back({});
  EXPECT_THROW(wall.swap_vertices(pos, vel), std::invalid_argument);
  EXPECT_EQ(pos.size(), 9u);
  EXPECT_EQ(vel.size(), 8u);
  EXPECT_EQ(wall.mesh().vertices.size(), 9u);
  vel.push_back({});
  for (auto& v : pos) v = Vec3{1, 2, 3};
  wall.swap_vertices(pos, vel);
  EXPECT_EQ(wall.mesh().vertices[4].y, 2.0);
  EXPECT_EQ(pos[4].y, grid.vertices[4].y);
}

// A sphere in a concave corner between two mesh faces touches both; on a convex ridge
// exactly above the edge it touches once, with the normal along the bisector.
TEST(MeshWall, ConcaveCornerAndConvexRidge) {
  const double r = 1e-3, dt = 1e-8, pen = 1e-6;
  // Floor z = 0 (x in [-5, 5] mm) and a vertical wall x = 0 facing -x (for x < 0).
  std::vector<std::array<Vec3, 3>> soup = {
      {Vec3{-5e-3, -5e-3, 0}, Vec3{0, -5e-3, 0}, Vec3{0, 5e-3, 0}},
      {Vec3{-5e-3, -5e-3, 0}, Vec3{0, 5e-3, 0}, Vec3{-5e-3, 5e-3, 0}},
      {Vec3{0, -5e-3, 0}, Vec3{0, -5e-3, 5e-3}, Vec3{0, 5e-3, 5e-3}},
      {Vec3{0, -5e-3, 0}, Vec3{0, 5e-3, 5e-3}, Vec3{0, 5e-3, 0}}};
  Simulation corner = single_sphere({-(r - pen), 0, r - pen}, {}, {}, r, dt);
  corner.add_wall(std::make_unique<MeshWall>("corner", 0, TriangleMesh::from_soup(soup, 1e-12)));
  corner.setup();
  EXPECT_EQ(corner.statistics().wall_contacts, 2u);
  const Vec3 f = corner.wall(0).force();
  EXPECT_NEAR(f.x, -f.z, 1e-9 * std::fabs(f.z)) << "equal overlaps on both faces";
  EXPECT_GT(f.x, 0.0);

  // Ridge: two faces sloping down from the edge along y at x = 0.
  std::vector<std::array<Vec3, 3>> ridge = {
      {Vec3{-5e-3, -5e-3, -5e-3}, Vec3{0, -5e-3, 0}, Vec3{0, 5e-3, 0}},
      {Vec3{-5e-3, -5e-3, -5e-3}, Vec3{0, 5e-3, 0}, Vec3{-5e-3, 5e-3, -5e-3}},
      {Vec3{0, -5e-3, 0}, Vec3{5e-3, -5e-3, -5e-3}, Vec3{5e-3, 5e-3, -5e-3}},
      {Vec3{0, -5e-3, 0}, Vec3{5e-3, 5e-3, -5e-3}, Vec3{0, 5e-3, 0}}};
  Simulation top = single_sphere({0, 0.3e-3, r - pen}, {}, {}, r, dt);
  top.add_wall(std::make_unique<MeshWall>("ridge", 0, TriangleMesh::from_soup(ridge, 1e-12)));
  top.setup();
  EXPECT_EQ(top.statistics().wall_contacts, 1u);
  const Vec3 fr = top.wall(0).force();
  EXPECT_NEAR(fr.x, 0.0, 1e-9 * std::fabs(fr.z));
  EXPECT_LT(fr.z, 0.0);
}

// A moving wall reports force and torque; the torque is r x F about the reference point.
TEST(Walls, MovingPlaneLoadAndTorque) {
  Simulation sim = single_sphere({2e-3, 1e-3, 1e-3 - 2e-6}, {}, {}, 1e-3, 1e-8);
  sim.add_wall(std::make_unique<PlaneWall>("lid", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  sim.wall(0).set_velocity({0, 0, 0.01});
  sim.wall(0).set_torque_reference({0, 0, 0});
  sim.run(10);
  const auto& p = sim.particles();
  EXPECT_NEAR(dynamic_cast<const PlaneWall&>(sim.wall(0)).point().z, 10 * 1e-8 * 0.01, 1e-15);
  const Vec3 f = sim.wall(0).force(), t = sim.wall(0).torque();
  EXPECT_LT(f.z, 0.0);
  const Vec3 c{p.x[0], p.y[0], dynamic_cast<const PlaneWall&>(sim.wall(0)).point().z};
  const Vec3 expected = cross(c, f);
  EXPECT_NEAR(t.x, expected.x, 1e-12 * std::fabs(expected.x));
  EXPECT_NEAR(t.y, expected.y, 1e-12 * std::fabs(expected.y));
  EXPECT_NEAR(p.fz[0] + f.z - p.mass[0] * -9.81, 0.0, 1e-12 * std::fabs(f.z)) << "action = reaction";
}

// A bed of particles settled on a plane: the plane carries their weight (the frictionless
// cylinder carries none of it).
TEST(Walls, SettledBedWeightOnFloor) {
  MaterialTable mt;
  const Material grain{"grain", 5e6, 0.3, 2500, 0.2, 0.4};
  Material wall = grain;
  wall.name = "wall";
  Material side = grain;
  side.name = "side";
  const int mg = mt.add(grain), mw = mt.add(wall), ms = mt.add(side);
  mt.set_pair(mg, ms, PairProperties{0.2, 0.0, 0.0});  // frictionless cylinder
  ParticleData p;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1), rr(1.6e-3, 2.4e-3);
  const double rc = 12e-3;
  int id = 0;
  for (int layer = 0; layer < 60 && id < 300; ++layer)
    for (int k = 0; k < 40 && id < 300; ++k) {
      const double x = u(rng) * (rc - 2.5e-3), y = u(rng) * (rc - 2.5e-3);
      if (x * x + y * y > (rc - 2.5e-3) * (rc - 2.5e-3)) continue;
      const Vec3 pos{x, y, 3e-3 + layer * 5e-3};
      bool clear = true;
      for (std::size_t j = 0; j < p.size() && clear; ++j) clear = norm(p.position(j) - pos) > 5e-3;
      if (clear) p.add(id++, pos, rr(rng), 2500, mg);
    }
  const double weight = p.total_mass() * 9.81;
  SimulationSettings s;
  s.dt = choose_time_step(0.0, 0.2, rayleigh_time_step(p, mt), "time step");
  Simulation sim(std::move(p), std::move(mt), s);
  sim.add_wall(std::make_unique<PlaneWall>("floor", mw, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  sim.add_wall(std::make_unique<CylinderWall>("cylinder", ms, 0.0, 0.0, rc));
  const std::size_t n = sim.particles().n_owned();
  ASSERT_GE(n, 250u);
  // Settled: translational kinetic energy below 1e-15 J per particle (spin about a vertical
  // axis meets no resistance from point contacts and is not counted).
  auto translational_ke = [&] {
    const auto& q = sim.particles();
    double e = 0.0;
    for (std::size_t i = 0; i < q.n_owned(); ++i)
      e += 0.5 * q.mass[i] * (q.vx[i] * q.vx[i] + q.vy[i] * q.vy[i] + q.vz[i] * q.vz[i]);
    return e;
  };
  double ke = 1.0;
  for (int block = 0; block < 2000; ++block) {
    sim.run(500);
    ke = translational_ke();
    if (block > 20 && ke < 1e-15 * n) break;
  }
  EXPECT_LT(ke, 1e-15 * n) << "bed did not settle";
  EXPECT_NEAR(-sim.wall(0).force().z, weight, 1e-3 * weight);
  std::printf("[ measured ] settled bed of %zu: floor force / weight - 1 = %.2e\n", n,
              -sim.wall(0).force().z / weight - 1.0);
  EXPECT_NEAR(sim.wall(1).force().z, 0.0, 1e-6 * weight);
  for (std::size_t i = 0; i < n; ++i) ASSERT_GT(sim.particles().z[i], 0.0);
}
