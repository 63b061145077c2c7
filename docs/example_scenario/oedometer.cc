// A one-dimensional compression (oedometer) test: spheres poured into a rigid cylinder,
// settled under gravity, then pressed by a piston (a plane wall) moving down at constant
// speed. Prints the piston stress against the axial strain. Usage: oedometer [N_SPHERES]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "dem/errors.h"
#include "dem/simulation.h"
#include "dem/time_step.h"
#include "lab/pour.h"

int main(int argc, char** argv) try {
  constexpr double kRadius = 6e-3, kPi = 3.14159265358979323846;
  dem::MaterialTable materials;
  materials.add(dem::Material{"soft glass", 0.6e9, 0.25, 2500, 0.5, 0.3, 0.0});
  dem::CloudSpec cloud;
  cloud.radii = {0.6e-3, 0.8e-3};
  cloud.count = argc > 1 ? std::stoul(argv[1]) : 300;
  cloud.density = 2500;
  cloud.cylinder_radius = kRadius;
  cloud.z_max = dem::cloud_height_for(cloud, 0.25);
  cloud.gap = 0.05e-3;
  dem::SimulationSettings s;
  dem::ParticleData p = dem::random_cloud_in_cylinder(cloud);
  s.dt = dem::choose_time_step(0.0, 0.2, dem::rayleigh_time_step(p, materials));
  dem::Simulation sim(std::move(p), std::move(materials), s);
  sim.add_wall(std::make_unique<dem::PlaneWall>("base", 0, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
  sim.add_wall(std::make_unique<dem::CylinderWall>("ring", 0, 0.0, 0.0, kRadius));
  while (sim.time() < 0.12) sim.run(1000);  // settle under gravity

  double top = 0.0;  // the specimen's height: the highest sphere top
  for (std::size_t i = 0; i < sim.particles().n_owned(); ++i)
    top = std::max(top, sim.particles().z[i] + sim.particles().radius[i]);
  const std::size_t piston = sim.add_wall(std::make_unique<dem::PlaneWall>(
      "piston", 0, dem::Vec3{0, 0, top}, dem::Vec3{0, 0, -1}));
  sim.invalidate_neighbor_list();
  sim.wall(piston).set_velocity(dem::Vec3{0, 0, -0.01});
  const double area = kPi * kRadius * kRadius;
  std::printf("axial strain, piston stress (kPa)\n");
  for (int row = 1; row <= 10; ++row) {
    sim.run(static_cast<std::size_t>(0.002 * top / 0.01 / sim.dt()));  // 0.2 % strain per row
    std::printf("%.4f, %.3f\n", 0.002 * row, sim.wall(piston).force().z / area * 1e-3);
  }
  sim.check_state();
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "oedometer: error: %s\n", e.what());
  return 2;
}
