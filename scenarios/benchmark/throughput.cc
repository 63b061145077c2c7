// Throughput benchmark: the settled 29,298-sphere packing of shared/bench with the physics of
// shared/bench/liggghts_bench.in (Hertz-Mindlin with tangential history, E = 54.6 GPa,
// nu = 0.3, e = 0.6, mu = 0.0963, dt = 2.5e-7 s, skin 0.3 mm, gravity, plane z = 0 and
// cylinder r = 31.75 mm). Runs warm-up steps, then times the requested steps.
//   dem_benchmark --data packing29k.data[.gz] [--steps 4000] [--warmup 1000] [--sort 1000]
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>

#include "io/data_file.h"
#include "dem/errors.h"
#include "dem/simulation.h"
#include "dem/time_step.h"

namespace {
double translational_ke(const dem::ParticleData& p) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    e += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
  return e;
}
}  // namespace

int main(int argc, char** argv) {
  std::string data;
  long steps = 4000, warmup = 1000, sort = 1000;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto next = [&]() -> const char* {
      if (a + 1 >= argc) {
        std::cerr << "dem_benchmark: " << arg << " needs a value\n";
        std::exit(2);
      }
      return argv[++a];
    };
    if (arg == "--data") data = next();
    else if (arg == "--steps") steps = std::atol(next());
    else if (arg == "--warmup") warmup = std::atol(next());
    else if (arg == "--sort") sort = std::atol(next());
    else {
      std::cerr << "usage: dem_benchmark --data FILE [--steps N] [--warmup N] [--sort N]\n";
      return 2;
    }
  }
  if (data.empty() || steps <= 0 || warmup < 0 || sort < 0) {
    std::cerr << "usage: dem_benchmark --data FILE [--steps N>0] [--warmup N>=0] [--sort N>=0]\n";
    return 2;
  }
  try {
    dem::MaterialTable materials;
    dem::Material steel{"steel", 5.46e10, 0.3, 7780, 0.6, 0.0963, 0.0};
    materials.add(steel);
    dem::DataFileContents contents = dem::read_lammps_data(data, 0);
    const std::size_t n = contents.particles.n_owned();
    dem::SimulationSettings s;
    s.dt = dem::choose_time_step(2.5e-7, 0.2, dem::rayleigh_time_step(contents.particles, materials));
    s.skin = 0.3e-3;
    s.sort_interval = static_cast<int>(sort);
    dem::Simulation sim(std::move(contents.particles), std::move(materials), s);
    sim.add_wall(std::make_unique<dem::PlaneWall>("zplane", 0, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
    sim.add_wall(std::make_unique<dem::CylinderWall>("zcylinder", 0, 0.0, 0.0, 0.03175));

    const auto t0 = std::chrono::steady_clock::now();
    std::cout << "translational KE at step 0: " << translational_ke(sim.particles()) << " J\n";
    sim.run(static_cast<std::size_t>(warmup));
    std::cout << "translational KE at step " << warmup << ": " << translational_ke(sim.particles())
              << " J\n";
    const auto t1 = std::chrono::steady_clock::now();
    const std::size_t builds0 = sim.neighbor_list().n_builds();
    sim.run(static_cast<std::size_t>(steps));
    const auto t2 = std::chrono::steady_clock::now();
    sim.check_state();
    const double loop = std::chrono::duration<double>(t2 - t1).count();
    const double warm = std::chrono::duration<double>(t1 - t0).count();
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const double peak = static_cast<double>(ru.ru_maxrss) * 1024.0;  // ru_maxrss is in KiB
    std::cout << "particles            " << n << "\n"
              << "warm-up steps        " << warmup << " (" << warm << " s)\n"
              << "timed steps          " << steps << "\n"
              << "loop time            " << loop << " s\n"
              << "particle-steps/s     " << n * static_cast<double>(steps) / loop << "\n"
              << "peak memory          " << peak / (1024.0 * 1024.0) << " MiB\n"
              << "peak memory/particle " << peak / n << " bytes\n"
              << "neighbour pairs      " << sim.neighbor_list().n_pairs() << "\n"
              << "list builds (timed)  " << sim.neighbor_list().n_builds() - builds0 << "\n"
              << "contacts             " << sim.statistics().pair_contacts << " pair, "
              << sim.statistics().wall_contacts << " wall\n"
              << "kinetic energy       " << sim.particles().kinetic_energy() << " J (translational "
              << translational_ke(sim.particles()) << " J, as LIGGGHTS' compute ke)\n";
  } catch (const dem::InputError& e) {
    std::cerr << "dem_benchmark: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dem_benchmark: error: " << e.what() << std::endl;
    return 1;
  }
  return 0;
}
