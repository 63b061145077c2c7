// The distributed step (dem/domain.h, dem/mpi_domain.h) against the serial one, run under
// mpirun on 2 and 3 ranks (ctest dem_mpi.np2, dem_mpi.np3). Every rank also runs the serial
// simulation of the whole specimen as the reference.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "dem/mpi_domain.h"
#include "dem/simulation.h"

using namespace dem;

namespace {

std::shared_ptr<Domain> g_domain;
constexpr double kSpacing = 0.98e-3;  // lattice of the specimen (m)
constexpr int kPerRow = 8;

// Glass-like spheres (soft, for a large time step) of radius 0.44-0.5 mm on a jittered
// lattice of spacing 0.98 mm (many touch from the start) in a box of 7.84 x 7.84 mm, thrown
// down at about 0.3 m/s onto the floor, with gravity.
ParticleData specimen(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.01e-3, 0.01e-3), rad(0.44e-3, 0.5e-3),
      vel(-0.05, 0.05);
  ParticleData p;
  const double h = kSpacing;
  for (std::size_t k = 0; k < n; ++k) {
    const int ix = static_cast<int>(k % kPerRow), iy = static_cast<int>((k / kPerRow) % kPerRow);
    const int iz = static_cast<int>(k / (kPerRow * kPerRow));
    const Vec3 x{(ix + 0.5) * h + jitter(rng), (iy + 0.5) * h + jitter(rng), (iz + 0.5) * h + jitter(rng)};
    p.add(static_cast<std::int64_t>(k), x, rad(rng), 2500.0, 0, {vel(rng), vel(rng), vel(rng) - 0.3});
  }
  return p;
}

MaterialTable glass() {
  MaterialTable m;
  m.add(Material{"glass", 5e7, 0.25, 2500.0, 0.5, 0.5, 0.0});
  return m;
}

std::unique_ptr<Simulation> box_simulation(std::shared_ptr<Domain> domain) {
  SimulationSettings s;
  s.dt = 3e-6;  // about 0.2 of the Rayleigh time step
  s.sort_interval = 100;
  auto sim = std::make_unique<Simulation>(specimen(500, 7), glass(), s, std::move(domain));
  const double w = kPerRow * kSpacing;
  sim->add_wall(std::make_unique<PlaneWall>("floor", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  sim->add_wall(std::make_unique<PlaneWall>("x0", 0, Vec3{0, 0, 0}, Vec3{1, 0, 0}));
  sim->add_wall(std::make_unique<PlaneWall>("x1", 0, Vec3{w, 0, 0}, Vec3{-1, 0, 0}));
  sim->add_wall(std::make_unique<PlaneWall>("y0", 0, Vec3{0, 0, 0}, Vec3{0, 1, 0}));
  sim->add_wall(std::make_unique<PlaneWall>("y1", 0, Vec3{0, w, 0}, Vec3{0, -1, 0}));
  return sim;
}

// Positions by id of all particles (gathered from every rank).
std::map<std::int64_t, Vec3> gather_positions(const Simulation& sim) {
  const ParticleData& p = sim.particles();
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    mine.push_back(static_cast<double>(p.id[i]));
    mine.push_back(p.x[i]); mine.push_back(p.y[i]); mine.push_back(p.z[i]);
  }
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size)), displ(static_cast<std::size_t>(size), 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    displ[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<double> all(static_cast<std::size_t>(total));
  MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displ.data(), MPI_DOUBLE,
                 MPI_COMM_WORLD);
  std::map<std::int64_t, Vec3> out;
  for (std::size_t k = 0; k < all.size(); k += 4)
    out[static_cast<std::int64_t>(all[k])] = {all[k + 1], all[k + 2], all[k + 3]};
  return out;
}

double largest_difference(const std::map<std::int64_t, Vec3>& a, const Simulation& serial) {
  const ParticleData& p = serial.particles();
  double d = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    const auto it = a.find(p.id[i]);
    if (it == a.end()) return 1e300;
    d = std::max(d, norm(it->second - p.position(i)));
  }
  return d;
}

double global_sum(Domain& d, double v) {
  d.sum(&v, 1);
  return v;
}

}  // namespace

TEST(Distributed, EveryParticleOwnedOnceAndBoxesBalanced) {
  auto sim = box_simulation(g_domain);
  sim->run(200);
  const auto pos = gather_positions(*sim);
  EXPECT_EQ(pos.size(), 500u);
  EXPECT_EQ(sim->n_particles_global(), 500u);
  const double mine = static_cast<double>(sim->particles().n_owned());
  EXPECT_EQ(global_sum(*g_domain, mine), 500.0);
  // Recursive bisection by count: within the rebalance threshold (1.1) of the mean, plus
  // what the particles moved since the last cut.
  const double largest = g_domain->max(mine);
  EXPECT_LE(largest, 1.25 * 500.0 / g_domain->size());
  if (g_domain->distributed()) {
    EXPECT_GT(sim->particles().n_ghost(), 0u);
  }
}

// The first steps reproduce the serial run to round-off (the sums over contacts run in
// another order); the contact counts are equal.
TEST(Distributed, FirstStepsMatchSerial) {
  auto serial = box_simulation(nullptr);
  auto dist = box_simulation(g_domain);
  for (int chunk = 0; chunk < 5; ++chunk) {
    serial->run(20);
    dist->run(20);
    EXPECT_EQ(dist->statistics().pair_contacts, serial->statistics().pair_contacts) << "after " << 20 * (chunk + 1) << " steps";
    EXPECT_EQ(dist->statistics().wall_contacts, serial->statistics().wall_contacts);
    EXPECT_GT(serial->statistics().pair_contacts, 50u);  // the specimen is in contact
    const double d = largest_difference(gather_positions(*dist), *serial);
    // Measured: 0 on 2 ranks, 9e-19 m on 3.
    EXPECT_LT(d, 1e-15) << "largest position difference after " << 20 * (chunk + 1) << " steps (m)";
  }
  // Wall loads are reductions: the floor's load equals the serial one to round-off.
  const Vec3 fd = dist->wall(0).force(), fs = serial->wall(0).force();
  EXPECT_NEAR(fd.z, fs.z, 1e-9 * std::fabs(fs.z) + 1e-15);
}

// After the settling has gone chaotic, statistics agree: mean height, coordination number.
TEST(Distributed, SettledStateAgreesStatistically) {
  auto serial = box_simulation(nullptr);
  auto dist = box_simulation(g_domain);
  serial->run(4000);
  dist->run(4000);
  const auto pos = gather_positions(*dist);
  double zs = 0.0, zd = 0.0;
  for (std::size_t i = 0; i < serial->particles().n_owned(); ++i) zs += serial->particles().z[i];
  for (const auto& kv : pos) zd += kv.second.z;
  zs /= 500.0;
  zd /= 500.0;
  // Mean height within 0.5 % (measured: 5e-6 relative on 2 and 3 ranks).
  EXPECT_NEAR(zd, zs, 0.005 * zs);
  EXPECT_NEAR(dist->coordination_number(), serial->coordination_number(), 0.15);
  const Vec3 fd = dist->wall(0).force(), fs = serial->wall(0).force();
  // The floor carries the weight: both within 5 % of each other.
  EXPECT_NEAR(fd.z, fs.z, 0.05 * std::fabs(fs.z));
}

// Linear momentum balance of one force computation: the contact forces on all particles
// (gravity taken out) and the loads on the walls sum to zero.
TEST(Distributed, LinearMomentumBalance) {
  auto dist = box_simulation(g_domain);
  dist->run(1500);
  const ParticleData& p = dist->particles();
  const Vec3 g = dist->settings().gravity;
  double f[3] = {0, 0, 0}, scale = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    const Vec3 c = p.force(i) - g * p.mass[i];
    f[0] += c.x; f[1] += c.y; f[2] += c.z;
    scale = std::max(scale, norm(c));
  }
  g_domain->sum(f, 3);
  scale = g_domain->max(scale);
  Vec3 total{f[0], f[1], f[2]};
  for (std::size_t w = 0; w < dist->n_walls(); ++w) total += dist->wall(w).force();
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(norm(total), 1e-10 * scale * 500.0);
}

// Two spheres pressed together slide sideways at a constant relative speed while carried
// across the cuts between the ranks' boxes: the tangential force keeps growing as in the
// serial run (contact history follows the particles by id), and the pair changes owner.
TEST(Distributed, ContactHistoryCrossesTheCuts) {
  auto build = [](std::shared_ptr<Domain> d) {
    ParticleData p;
    const double r = 0.5e-3;
    // Anchors along x (out of reach of the pair, untouched): their extent along x sets the
    // cuts normal to x.
    for (int k = 0; k < 60; ++k) p.add(100 + k, {-6e-3 + 12e-3 * (k + 0.5) / 60.0, 0.0, 2e-3}, 0.05e-3, 2500, 0);
    const double overlap = 10e-6;
    p.add(1, {-4e-3, 0.0, 0.0}, r, 2500, 0, {5.0, 0.01, 0.0});
    p.add(2, {-4e-3, 0.0, -(2 * r - overlap)}, r, 2500, 0, {5.0, 0.0, 0.0});
    p.fixed[60] = 1;  // the pair moves with prescribed velocities
    p.fixed[61] = 1;
    MaterialTable m;
    m.add(Material{"glass", 5e7, 0.25, 2500.0, 0.5, 5.0, 0.0});  // mu = 5: no sliding
    SimulationSettings s;
    s.dt = 1e-6;
    s.gravity = Vec3{};
    s.sort_interval = 50;
    return std::make_unique<Simulation>(std::move(p), std::move(m), s, std::move(d));
  };
  auto serial = build(nullptr);
  auto dist = build(g_domain);
  auto force_on_1 = [](const Simulation& sim, Domain& d, double& fy, double& owner) {
    const ParticleData& p = sim.particles();
    double v[2] = {0.0, 0.0};
    for (std::size_t i = 0; i < p.n_owned(); ++i)
      if (p.id[i] == 1) {
        v[0] = p.fy[i];
        v[1] = d.rank();
      }
    d.sum(v, 2);
    fy = v[0];
    owner = v[1];
  };
  double last_owner = -1.0, prev = 0.0;
  int owner_changes = 0, steps_growing = 0;
  const int n_steps = 1600;  // 8 mm at 5 m/s
  double worst = 0.0;
  for (int s = 0; s < n_steps; ++s) {
    serial->run(1);
    dist->run(1);
    double fy = 0.0, owner = 0.0;
    force_on_1(*dist, *g_domain, fy, owner);
    const ParticleData& ps = serial->particles();
    double fy_serial = 0.0;
    for (std::size_t i = 0; i < ps.n_owned(); ++i)
      if (ps.id[i] == 1) fy_serial = ps.fy[i];
    worst = std::max(worst, std::fabs(fy - fy_serial) / std::max(std::fabs(fy_serial), 1e-30));
    if (last_owner >= 0.0 && owner != last_owner) ++owner_changes;
    last_owner = owner;
    steps_growing += (std::fabs(fy) > std::fabs(prev));
    prev = fy;
  }
  EXPECT_GE(owner_changes, g_domain->size() - 1) << "the pair should cross every cut";
  EXPECT_EQ(steps_growing, n_steps) << "the tangential force must grow at every step";
  EXPECT_LT(worst, 1e-12) << "largest relative difference of the tangential force from the serial run";
  EXPECT_GT(std::fabs(prev), 0.0);
}

namespace {

// The portable state of sim (written by rank 0), on every rank.
std::string portable_state(const Simulation& sim) {
  std::ostringstream out;
  sim.save_state(out);
  std::string bytes = out.str();
  long n = static_cast<long>(bytes.size());
  MPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  bytes.resize(static_cast<std::size_t>(n));
  MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
  return bytes;
}

double difference(const std::map<std::int64_t, Vec3>& a, const std::map<std::int64_t, Vec3>& b) {
  if (a.size() != b.size()) return 1e300;
  double d = 0.0;
  for (const auto& [id, x] : a) {
    const auto it = b.find(id);
    if (it == b.end()) return 1e300;
    d = std::max(d, norm(it->second - x));
  }
  return d;
}

constexpr int kBeforeSave = 300, kAfterSave = 60;

}  // namespace

// A checkpoint of the distributed run restarts on one process and on the same number, and
// continues as the uninterrupted run to round-off (the restart rebuilds the lists). dem_mpi.np2
// also writes it to $GB_MPI_CHECKPOINT_OUT with the uninterrupted positions, and dem_mpi.np3
// restarts from that file on 3 ranks ($GB_MPI_CHECKPOINT_IN).
TEST(Distributed, CheckpointRestartsOnOtherRankCounts) {
  auto run = box_simulation(g_domain);
  run->run(kBeforeSave);
  const std::string state = portable_state(*run);
  run->run(kAfterSave);
  const auto reference = gather_positions(*run);

  auto serial = box_simulation(nullptr);  // 1 process
  std::istringstream in1(state);
  serial->load_state(in1);
  serial->run(kAfterSave);
  std::map<std::int64_t, Vec3> serial_pos;
  for (std::size_t i = 0; i < serial->particles().n_owned(); ++i)
    serial_pos[serial->particles().id[i]] = serial->particles().position(i);
  EXPECT_LT(difference(serial_pos, reference), 1e-15) << "restarted on 1 process (m)";
  EXPECT_EQ(serial->step_count(), static_cast<std::size_t>(kBeforeSave + kAfterSave));

  auto same = box_simulation(g_domain);
  std::istringstream in2(state);
  same->load_state(in2);
  same->run(kAfterSave);
  EXPECT_LT(difference(gather_positions(*same), reference), 1e-15) << "restarted on the same ranks (m)";
  EXPECT_EQ(same->statistics().pair_contacts, run->statistics().pair_contacts);

  // Across mpirun invocations: written by one rank count, restarted by another.
  if (const char* path = std::getenv("GB_MPI_CHECKPOINT_OUT"); path && g_domain->rank() == 0) {
    std::ofstream f(path, std::ios::binary);
    const long n = static_cast<long>(state.size());
    f.write(reinterpret_cast<const char*>(&n), sizeof n);
    f.write(state.data(), n);
    for (const auto& [id, x] : reference) {
      f.write(reinterpret_cast<const char*>(&id), sizeof id);
      f.write(reinterpret_cast<const char*>(&x), sizeof x);
    }
    ASSERT_TRUE(f.good()) << path;
  }
  if (const char* path = std::getenv("GB_MPI_CHECKPOINT_IN")) {
    std::ifstream f(path, std::ios::binary);
    ASSERT_TRUE(f.good()) << "cannot read " << path << " (written by dem_mpi.np2)";
    long n = 0;
    f.read(reinterpret_cast<char*>(&n), sizeof n);
    std::string other(static_cast<std::size_t>(n), '\0');
    f.read(other.data(), n);
    std::map<std::int64_t, Vec3> other_reference;
    std::int64_t id = 0;
    Vec3 x;
    while (f.read(reinterpret_cast<char*>(&id), sizeof id) && f.read(reinterpret_cast<char*>(&x), sizeof x))
      other_reference[id] = x;
    ASSERT_EQ(other_reference.size(), 500u);
    auto restarted = box_simulation(g_domain);
    std::istringstream in3(other);
    restarted->load_state(in3);
    restarted->run(kAfterSave);
    EXPECT_LT(difference(gather_positions(*restarted), other_reference), 1e-15)
        << "restarted on " << g_domain->size() << " ranks from the checkpoint of another count (m)";
  }
}

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  // Started without mpirun: one rank (an MPI singleton), so that the helpers' MPI calls work.
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  if (mpi.rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int result = 0;
  {
    g_domain = make_domain();
    result = RUN_ALL_TESTS();
    g_domain.reset();
  }
  // A failure on any rank fails the run.
  int worst = result;
  MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (!initialised) MPI_Finalize();
  return worst;
}
