// Throughput benchmark on the shared 29,298-sphere cases of shared/bench with the physics of
// shared/bench/liggghts_bench.in and liggghts_confined.in (Hertz-Mindlin with tangential
// history, E = 54.6 GPa, nu = 0.3, e = 0.6, mu = 0.0963, dt = 2.5e-7 s, skin 0.3 mm,
// gravity, plane z = 0 and cylinder r = 31.75 mm; the confined case adds the plane z = TOP
// with normal -z). Runs warm-up steps, then times the requested steps.
//
//   dem_benchmark --data FILE[.gz] [--top Z] [--steps 4000] [--warmup 1000] [--sort 1000]
//                 [--max-overlap 0.05]   (largest initial overlap / smaller radius accepted)
//       one case: the walls of the sparse case, plus the top plane z = Z if --top is given
//   dem_benchmark --bench DIR [--case sparse|confined|both] [--steps N] [--warmup N] ...
//       the shared cases from DIR: sparse = packing29k.data.gz (4,000 timed steps),
//       confined = confined29k.data.gz with TOP = 0.035478581202732 m (2,000 timed steps);
//       --steps / --warmup override both.
//   --mesh-plates H (either form): the plane z = 0 and the top plane become flat triangle
//       meshes (MeshWall) with square cells of H m, two triangles each: the same geometry,
//       to measure the cost of mesh-wall contacts against the primitive planes.
//
// Under `mpirun -np N` the specimen is cut into N boxes (dem/mpi_domain.h); the loop time is
// the slowest rank's, contact counts and energies are totals, memory is per rank.
//
// Prints particle-steps per second, the mean contact counts over the timed steps (sphere-
// sphere and wall contacts, per particle), nanoseconds per contact per step, peak memory
// and the translational kinetic energy (LIGGGHTS' compute ke) after the warm-up and at the end.
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "io/data_file.h"
#include "dem/errors.h"
#include "dem/mpi_domain.h"
#include "dem/simulation.h"
#include "dem/time_step.h"
#include "io/number_format.h"
#include "scenarios/common/run_main.h"

namespace {

// Height of the top plane of the confined case (shared/bench/README.md).
constexpr double kConfinedTop = 0.035478581202732;
constexpr double kCylinderRadius = 0.03175;  // m
constexpr double kTimeStep = 2.5e-7;         // s
constexpr double kSkin = 0.3e-3;             // m
constexpr long kSparseSteps = 4000, kConfinedSteps = 2000, kWarmupSteps = 1000;

struct BenchCase {
  std::string name;
  std::string data;
  bool has_top = false;
  double top = 0.0;
  long steps = kSparseSteps;
  long warmup = kWarmupSteps;
  double mesh_cell = 0.0;  // > 0: the planes as triangle meshes with this cell size (m)
};

// Flat square plate z = height over [-half, half]^2 with cells of about `cell` m, two
// triangles per cell, normal +z (up) or -z.
dem::TriangleMesh flat_plate(double height, double half, double cell, bool up) {
  const int nc = std::max(1, static_cast<int>(std::ceil(2.0 * half / cell)));
  const double h = 2.0 * half / nc;
  dem::TriangleMesh m;
  for (int iy = 0; iy <= nc; ++iy)
    for (int ix = 0; ix <= nc; ++ix) m.vertices.push_back({-half + ix * h, -half + iy * h, height});
  auto v = [nc](int ix, int iy) { return static_cast<std::uint32_t>(iy * (nc + 1) + ix); };
  for (int iy = 0; iy < nc; ++iy)
    for (int ix = 0; ix < nc; ++ix) {
      const std::uint32_t a = v(ix, iy), b = v(ix + 1, iy), c = v(ix + 1, iy + 1), d = v(ix, iy + 1);
      if (up) {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({a, c, d});
      } else {
        m.triangles.push_back({a, c, b});
        m.triangles.push_back({a, d, c});
      }
    }
  return m;
}

// Resident memory of this process now (bytes; /proc/self/statm), 0 where it cannot be read.
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double pages = 0.0, resident = 0.0;
  if (!(statm >> pages >> resident)) return 0.0;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE));
}

// CPU time of this process (s): on a shared machine it is less disturbed than wall time.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Over all ranks.
double translational_ke(dem::Simulation& sim) {
  const dem::ParticleData& p = sim.particles();
  double e = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    e += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
  sim.domain().sum(&e, 1);
  return e;
}

// The case's specimen in its walls: the plane z = 0 (or a flat mesh), the cylinder and, for
// the confined case, the top plane. n: the spheres of the file (all ranks').
std::unique_ptr<dem::Simulation> make_case(const BenchCase& c, long sort, double max_overlap,
                                           const std::shared_ptr<dem::Domain>& domain, std::size_t& n) {
  dem::MaterialTable materials;
  dem::Material steel{"steel", 5.46e10, 0.3, 7780, 0.6, 0.0963, 0.0};
  materials.add(steel);
  dem::DataFileContents contents = dem::read_lammps_data(c.data, 0, max_overlap);
  n = contents.particles.n_owned();
  dem::SimulationSettings s;
  s.dt = dem::choose_time_step(kTimeStep, 0.2, dem::rayleigh_time_step(contents.particles, materials));
  s.skin = kSkin;
  s.sort_interval = static_cast<int>(sort);
  auto sim = std::make_unique<dem::Simulation>(std::move(contents.particles), std::move(materials), s, domain);
  constexpr double kPlateHalf = 1.1 * kCylinderRadius;  // half width of a meshed plate (m)
  if (c.mesh_cell > 0.0)
    sim->add_wall(std::make_unique<dem::MeshWall>("zplane", 0, flat_plate(0.0, kPlateHalf, c.mesh_cell, true)));
  else
    sim->add_wall(std::make_unique<dem::PlaneWall>("zplane", 0, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
  sim->add_wall(std::make_unique<dem::CylinderWall>("zcylinder", 0, 0.0, 0.0, kCylinderRadius));
  if (c.has_top && c.mesh_cell > 0.0)
    sim->add_wall(std::make_unique<dem::MeshWall>("ztop", 0, flat_plate(c.top, kPlateHalf, c.mesh_cell, false)));
  else if (c.has_top)
    sim->add_wall(std::make_unique<dem::PlaneWall>("ztop", 0, dem::Vec3{0, 0, c.top}, dem::Vec3{0, 0, -1}));
  return sim;
}

// Under mpirun: the balance of the ranks over the timed loop (own_loop and comm: this rank's
// loop and communication seconds).
void report_ranks(std::ostream& out, dem::Simulation& sim, dem::Domain& domain, double own_loop, double comm,
                  double collectives, double steps, double share) {
  const double ghosts = domain.max(static_cast<double>(sim.particles().n_ghost()));
  const double owned_max = domain.max(static_cast<double>(sim.particles().n_owned()));
  const double comm_max = domain.max(comm), comm_min = -domain.max(-comm);
  const double work_max = domain.max(own_loop - comm), work_min = -domain.max(comm - own_loop);
  const double pairs_here = static_cast<double>(sim.neighbor_list().n_pairs());
  const double pairs_max = domain.max(pairs_here), pairs_min = -domain.max(-pairs_here);
  out << "boxes re-cut         " << domain.n_recuts() << " times\n"
      << "owned per rank (max) " << owned_max << " (mean " << share << ")\n"
      << "ghosts per rank (max) " << ghosts << "\n"
      << "communication        " << comm_min << " - " << comm_max
      << " s of the loop per rank (waiting included), " << collectives / steps
      << " collectives per step\n"
      << "computation          " << work_min << " - " << work_max << " s of the loop per rank\n"
      << "listed pairs         " << pairs_min << " - " << pairs_max << " per rank\n";
}

// start_rss: the resident memory of the process before the first case was read (the MPI
// runtime and the libraries), to tell the simulation's own memory from theirs.
void run_case(const BenchCase& c, long sort, double max_overlap,
              const std::shared_ptr<dem::Domain>& domain, double start_rss) {
  std::size_t n = 0;
  const std::unique_ptr<dem::Simulation> made = make_case(c, sort, max_overlap, domain, n);
  dem::Simulation& sim = *made;
  const bool root = domain->rank() == 0;
  std::ostringstream null_stream;
  std::ostream& out = root ? std::cout : null_stream;  // rank 0 reports

  // Contact counts summed over the timed steps (a hook runs after each force computation).
  bool counting = false;
  double pair_sum = 0.0, wall_sum = 0.0;
  sim.add_step_hook([&](dem::Simulation& m) {
    if (!counting) return;
    pair_sum += static_cast<double>(m.statistics().pair_contacts);
    wall_sum += static_cast<double>(m.statistics().wall_contacts);
  });

  out << std::setprecision(12);
  out << "case                 " << c.name << " (" << c.data << ")\n";
  if (domain->distributed()) out << "ranks                " << domain->size() << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  out << "translational KE at step 0: " << translational_ke(sim) << " J\n";
  sim.run(static_cast<std::size_t>(c.warmup));
  out << "translational KE at step " << c.warmup << ": " << translational_ke(sim) << " J\n";
  domain->max(0.0);  // every rank starts the timed loop together
  const auto t1 = std::chrono::steady_clock::now();
  const double comm0 = domain->communication_seconds();
  const std::size_t coll0 = domain->n_collectives();
  const double cpu1 = cpu_seconds();
  const std::size_t builds0 = sim.neighbor_list().n_builds();
  counting = true;
  sim.run(static_cast<std::size_t>(c.steps));
  counting = false;
  const auto t2 = std::chrono::steady_clock::now();
  const double comm = domain->communication_seconds() - comm0;
  const double collectives = static_cast<double>(domain->n_collectives() - coll0);
  const double cpu = domain->max(cpu_seconds() - cpu1);
  sim.check_state();
  const double loop = domain->max(std::chrono::duration<double>(t2 - t1).count());
  const double warm = domain->max(std::chrono::duration<double>(t1 - t0).count());
  const double steps = static_cast<double>(c.steps);
  const double pairs = pair_sum / steps, walls = wall_sum / steps;  // mean contacts per step
  const double per_contact = (pairs + walls) > 0.0 ? loop / (steps * (pairs + walls)) : 0.0;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  // ru_maxrss is in KiB; the largest rank's, per particle of a rank's share.
  const double peak = domain->max(static_cast<double>(ru.ru_maxrss) * 1024.0);
  const double share = static_cast<double>(n) / domain->size();
  const double start = domain->max(start_rss);
  const double above = domain->max(static_cast<double>(ru.ru_maxrss) * 1024.0 - start_rss);
  const double builds = domain->max(static_cast<double>(sim.neighbor_list().n_builds() - builds0));
  double pairs_listed = static_cast<double>(sim.neighbor_list().n_pairs());
  domain->sum(&pairs_listed, 1);
  const double ke = sim.kinetic_energy(), tke = translational_ke(sim);
  out << "particles            " << n << "\n"
            << "walls                " << sim.n_walls() << (c.has_top ? " (plane z = 0, cylinder, top plane)" : " (plane z = 0, cylinder)")
            << (c.mesh_cell > 0.0 ? ", planes as triangle meshes\n" : "\n")
            << "warm-up steps        " << c.warmup << " (" << warm << " s)\n"
            << "timed steps          " << c.steps << "\n"
            << "loop time            " << loop << " s (CPU time " << cpu << " s)\n"
            << "particle-steps/s     " << n * steps / loop << "\n"
            << "peak memory          " << peak / (1024.0 * 1024.0) << " MiB\n"
            << "peak memory/particle " << peak / share << " bytes" << (domain->distributed() ? " (per rank)\n" : "\n")
            << "memory before case   " << start / (1024.0 * 1024.0) << " MiB (runtime and libraries)\n"
            << "peak above that      " << above / share << " bytes/particle" << (domain->distributed() ? " (per rank)\n" : "\n")
            << "neighbour pairs      " << pairs_listed << (domain->distributed() ? " (pairs with ghosts counted by both ranks)\n" : "\n")
            << "list builds (timed)  " << builds << "\n"
            << "contacts             " << sim.statistics().pair_contacts << " pair, "
            << sim.statistics().wall_contacts << " wall (last step)\n"
            << "contacts (mean)      " << pairs << " sphere-sphere, " << walls << " wall\n"
            << "contacts/particle    " << pairs / n << " sphere-sphere (coordination number "
            << 2.0 * pairs / n << "), " << walls / n << " wall\n"
            << "ns/contact/step      " << per_contact * 1e9 << "\n"
            << "ns/particle-step     " << loop / (steps * n) * 1e9 << "\n"
            << "kinetic energy       " << ke << " J (translational " << tke
            << " J, as LIGGGHTS' compute ke)\n";
  if (domain->distributed())
    report_ranks(out, sim, *domain, std::chrono::duration<double>(t2 - t1).count(), comm, collectives, steps, share);
}

constexpr const char* kUsage =
    "dem_benchmark (--data FILE [--top Z] | --bench DIR [--case sparse|confined|both]) [--steps N>0] "
    "[--warmup N>=0] [--sort N>=0] [--max-overlap F] [--mesh-plates H]";

// A number option's text as a number in [lo, hi]; InputError naming the option otherwise.
double option_value(const scenarios::CommandLine& cl, const std::string& option, double fallback, double lo,
                    double hi, const std::string& allowed) {
  if (!cl.given(option)) return fallback;
  const std::string v = cl.text(option);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
    throw dem::InputError(option + " = '" + v + "': allowed: " + allowed);
  return x;
}

// A whole number of steps >= lo (fallback when not given).
long step_count(const scenarios::CommandLine& cl, const std::string& option, long fallback, long lo) {
  const double v = cl.number(option, static_cast<double>(fallback));
  if (!(v >= static_cast<double>(lo)) || v != std::floor(v))
    throw dem::InputError(option + " = " + dem::format_number(v, 12) + ": allowed: a whole number >= " +
                          std::to_string(lo));
  return static_cast<long>(v);
}

// The cases the command line asks for.
std::vector<BenchCase> cases_of(const scenarios::CommandLine& cl) {
  const std::string data = cl.text("--data"), bench_dir = cl.text("--bench"), which = cl.text("--case", "both");
  if (data.empty() == bench_dir.empty()) throw dem::InputError("give one of --data FILE and --bench DIR");
  if (!bench_dir.empty() && which != "sparse" && which != "confined" && which != "both")
    throw dem::InputError("--case = '" + which + "': allowed: sparse, confined, both");
  if (!bench_dir.empty() && cl.given("--top")) throw dem::InputError("--top goes with --data, not --bench");
  const double top = option_value(cl, "--top", 0.0, std::numeric_limits<double>::min(),
                                  std::numeric_limits<double>::max(), "the height of the top plane in m, > 0");
  std::vector<BenchCase> cases;
  if (!data.empty()) {
    cases.push_back({cl.given("--top") ? "confined" : "sparse", data, cl.given("--top"), top, kSparseSteps, kWarmupSteps});
  } else {
    if (which != "confined")
      cases.push_back({"sparse", bench_dir + "/packing29k.data.gz", false, 0.0, kSparseSteps, kWarmupSteps});
    if (which != "sparse")
      cases.push_back({"confined", bench_dir + "/confined29k.data.gz", true, kConfinedTop, kConfinedSteps, kWarmupSteps});
  }
  const double mesh_cell = option_value(cl, "--mesh-plates", 0.0, 1e-4, 0.1, "a cell size in m in [1e-4, 0.1]");
  for (BenchCase& c : cases) {
    c.steps = step_count(cl, "--steps", c.steps, 1);
    c.warmup = step_count(cl, "--warmup", c.warmup, 0);
    c.mesh_cell = mesh_cell;
  }
  return cases;
}

}  // namespace

int main(int argc, char** argv) {
  dem::MpiSession mpi(argc, argv);
  scenarios::CommandLineOptions options;
  options.numbers = {"--steps", "--warmup", "--sort"};
  options.texts = {"--data", "--bench", "--case", "--top", "--max-overlap", "--mesh-plates"};
  options.takes_file = false;
  const scenarios::CommandLine cl = scenarios::parse_options(argc, argv, "dem_benchmark", kUsage, options);
  if (cl.exit_now) return *cl.exit_now;
  return scenarios::run_main("dem_benchmark", [&]() -> int {
    const std::vector<BenchCase> cases = cases_of(cl);
    const long sort = step_count(cl, "--sort", 1000, 0);
    const double max_overlap = option_value(cl, "--max-overlap", dem::kDefaultMaxOverlapFraction, 0.0, 1.0,
                                            "a fraction of the smaller radius in [0, 1]");
    const std::shared_ptr<dem::Domain> domain = dem::make_domain();
    const double start_rss = resident_bytes();
    for (std::size_t k = 0; k < cases.size(); ++k) {
      if (k > 0 && domain->rank() == 0) std::cout << "\n";
      run_case(cases[k], sort, max_overlap, domain, start_rss);
    }
    return dem::kExitSuccess;
  });
}
