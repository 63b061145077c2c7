// Checkpoints: a run split by a checkpoint and a restart reproduces the unsplit run exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <unistd.h>

#include "dem/errors.h"
#include "lab/pour.h"
#include "dem/simulation.h"
#include "dem/time_step.h"

using namespace dem;

namespace {

// A pour into a cylinder with a mesh floor and a servo-controlled cap plate: particle
// contacts, mesh and primitive walls, a rigid body, re-sorting and list rebuilds.
Simulation build() {
  MaterialTable mt;
  Material m;
  m.name = "grain";
  m.youngs_modulus = 5e8;
  m.poisson_ratio = 0.3;
  m.density = 2500;
  m.restitution = 0.5;
  m.friction = 0.4;
  mt.add(m);
  CloudSpec c;
  c.radii = {0.8e-3, 1.0e-3, 1.2e-3};
  c.count = 150;
  c.density = 2500;
  c.cylinder_radius = 8e-3;
  c.z_min = 0.5e-3;
  c.z_max = 30e-3;
  c.gap = 0.05e-3;
  c.seed = 11;
  ParticleData p = random_cloud_in_cylinder(c);
  SimulationSettings s;
  s.dt = choose_time_step(0.0, 0.2, rayleigh_time_step(p, mt), "time step");
  s.sort_interval = 200;
  s.contact.rolling = RollingModel::epsd;
  Simulation sim(std::move(p), std::move(mt), s);
  std::vector<std::array<Vec3, 3>> soup;
  for (int i = -5; i < 5; ++i)
    for (int j = -5; j < 5; ++j) {
      const double h = 2e-3;
      const Vec3 a{i * h, j * h, 0}, b{(i + 1) * h, j * h, 0}, cc{(i + 1) * h, (j + 1) * h, 0},
          d{i * h, (j + 1) * h, 0};
      soup.push_back({a, b, cc});
      soup.push_back({a, cc, d});
    }
  sim.add_wall(std::make_unique<MeshWall>("floor", 0, TriangleMesh::from_soup(soup, 1e-12)));
  sim.add_wall(std::make_unique<CylinderWall>("ring", 0, 0, 0, 8e-3));
  const std::size_t cap = sim.add_wall(std::make_unique<PlaneWall>("cap", 0, Vec3{0, 0, 31e-3}, Vec3{0, 0, -1}));
  auto body = std::make_unique<RigidBody>("cap", Vec3{0, 0, 31e-3}, 0.0, Vec3{});
  body->attach_wall(sim, cap);
  ServoSettings servo;
  servo.target_force = 0.5;
  servo.max_speed = 0.2;
  body->set_servo(2, servo);
  sim.add_body(std::move(body));
  return sim;
}

std::string row(const Simulation& sim) {
  char buf[512];
  const Vec3 f0 = sim.wall(0).force(), f2 = sim.wall(2).force();
  std::snprintf(buf, sizeof buf, "%zu %.17g %.17g %zu %.17g %.17g %.17g %.17g %.17g\n", sim.step_count(),
                sim.time(), sim.particles().kinetic_energy(), sim.statistics().pair_contacts,
                f0.x, f0.z, f2.z, sim.body(0).position().z, sim.particles().x[17]);
  return buf;
}

}  // namespace

TEST(Checkpoint, SplitRunReproducesUnsplitRunExactly) {
  const auto dir = std::filesystem::temp_directory_path() / ("gb_ckpt_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "run.ckpt").string();
  const int first = 40000, second = 20000, every = 500;

  Simulation whole = build();
  std::string reference;
  for (int k = 0; k < (first + second) / every; ++k) {
    whole.run(every);
    if (k >= first / every) reference += row(whole);
  }

  Simulation part = build();
  part.run(first);
  part.save_checkpoint(path);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp")) << "checkpoint written via a temporary";
  Simulation restarted = build();
  restarted.load_checkpoint(path);
  std::string continued;
  for (int k = 0; k < second / every; ++k) {
    restarted.run(every);
    continued += row(restarted);
  }
  EXPECT_GT(whole.neighbor_list().n_builds(), 5u) << "the test should span list rebuilds";
  EXPECT_GT(whole.body(0).displacement().z * -1.0, 1e-3) << "the cap should have moved";
  EXPECT_GT(whole.statistics().pair_contacts, 30u) << "the particles should have landed";
  EXPECT_EQ(std::count(reference.begin(), reference.end(), '\n'), second / every);
  EXPECT_EQ(continued, reference);
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, MissingOrForeignFileIsRefused) {
  Simulation sim = build();
  try {
    sim.load_checkpoint("/nonexistent/run.ckpt");
    ADD_FAILURE() << "missing checkpoint accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run.ckpt"), std::string::npos);
  }
  const auto file = std::filesystem::temp_directory_path() / ("gb_bad_" + std::to_string(::getpid()));
  { std::FILE* f = std::fopen(file.c_str(), "wb"); std::fputs("not a checkpoint", f); std::fclose(f); }
  EXPECT_THROW(sim.load_checkpoint(file.string()), InputError);
  std::filesystem::remove(file);
}
