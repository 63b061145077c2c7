#pragma once
// The communication seam of the time step. A Domain says which particles this process owns
// and keeps, behind them, copies ("ghosts") of the other processes' particles that may touch
// its own before the next neighbour-list build. The serial Domain (this header) owns
// everything and has nothing to exchange; MpiDomain (dem/mpi_domain.h) cuts space into one
// box per MPI rank by recursive coordinate bisection.
//
// How the step uses it (Simulation, dem/simulation.cc), when distributed():
//  - at a neighbour-list build: ghosts dropped, migrate() moves every owned particle that
//    left this process's box to its owner, with its contact history as a payload; the
//    boxes are re-cut first when the particle counts are out of balance; then build_ghosts();
//  - at every other step: update_ghosts_or_rebuild() copies positions and velocities from
//    the owners, and carries the rebuild decision;
//  - a pair of an owned particle and a ghost is computed on both processes and each keeps
//    the force on its own particle (no reverse communication), the contact history of such
//    a pair is kept on both, keyed by global particle id;
//  - wall loads, glued-particle loads, contact counts and the rebuild decision are
//    reductions (sum(), max()), identical on every process, so that every process advances
//    the walls and rigid bodies identically.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "dem/vec3.h"

namespace dem {

class ParticleData;

// Variable-length data per owned particle (its contact history, Simulation's format), in
// CSR form: particle i's values are data[offset[i] .. offset[i+1]).
struct ParticlePayload {
  std::vector<std::size_t> offset{0};
  std::vector<double> data;
  std::size_t n_particles() const { return offset.size() - 1; }
  const double* begin(std::size_t i) const { return data.data() + offset[i]; }
  std::size_t length(std::size_t i) const { return offset[i + 1] - offset[i]; }
  void clear() {
    offset.assign(1, 0);
    data.clear();
  }
  // Closes particle i's record after its values were appended to data.
  void close_particle() { offset.push_back(data.size()); }
};

// Axis-aligned box [lo, hi) (half open, so that a point on a cut has one owner).
struct DomainBox {
  Vec3 lo{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity()};
  Vec3 hi{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity()};
  bool contains(const Vec3& x) const {
    return x.x >= lo.x && x.x < hi.x && x.y >= lo.y && x.y < hi.y && x.z >= lo.z && x.z < hi.z;
  }
  // Squared distance from x to the box (0 inside).
  double distance2(const Vec3& x) const;
};

// Recursive coordinate bisection of all space into `parts` boxes holding about equal numbers
// of the points: each cut is normal to the longest extent of its points, and splits them in
// the proportion of the parts on either side. Deterministic for given points in given order.
std::vector<DomainBox> recursive_bisection(const std::vector<Vec3>& points, int parts);

class Domain {
 public:
  virtual ~Domain() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  bool distributed() const { return size() > 1; }

  // Reductions over the processes; every process receives the same values (sums are taken
  // in rank order).
  virtual void sum(double* values, std::size_t n) { (void)values; (void)n; }
  virtual double max(double v) { return v; }
  virtual std::uint64_t sum(std::uint64_t v) { return v; }
  // Rank root's values to every process.
  virtual void broadcast(double* values, std::size_t n, int root) {
    (void)values;
    (void)n;
    (void)root;
  }

  // Given the same particles on every process (the whole specimen, as every process builds
  // it), keeps this process's share and cuts the boxes by particle count; payload (if given,
  // one record per particle) is kept alongside.
  virtual void partition(ParticleData& p, ParticlePayload* payload = nullptr) {
    (void)p;
    (void)payload;
  }
  // Every process's values, concatenated in rank order, on rank 0 (empty elsewhere).
  virtual std::vector<double> gather(const std::vector<double>& mine) { return mine; }
  // At a neighbour-list build (no ghosts): sends each owned particle outside this process's
  // box, with its payload record, to its owner. Afterwards the owned particles are the kept
  // ones in their order, then the received ones in rank order; payload matches.
  virtual void migrate(ParticleData& p, ParticlePayload& payload) { (void)p; (void)payload; }
  // Appends as ghosts the other processes' particles within `width` of this box, and keeps
  // the lists for update_ghosts_or_rebuild().
  virtual void build_ghosts(ParticleData& p, double width) { (void)p; (void)width; }
  // Refreshes the ghosts' positions, velocities and angular velocities from their owners and,
  // in the same exchange, takes the neighbour-list decision: returns true when any process
  // wants a rebuild (rebuild_here from this one); the ghosts are then rebuilt.
  virtual bool update_ghosts_or_rebuild(ParticleData& p, bool rebuild_here) {
    (void)p;
    return rebuild_here;
  }
  // This process's box and every process's.
  virtual DomainBox box() const { return DomainBox{}; }
  virtual std::vector<DomainBox> boxes() const { return {DomainBox{}}; }
  // Number of re-cuts of the boxes so far (load balancing).
  virtual std::size_t n_recuts() const { return 0; }
  // Wall-clock seconds this process spent in communication so far (waiting for the others
  // included), and the number of collective operations it took part in.
  virtual double communication_seconds() const { return 0.0; }
  virtual std::size_t n_collectives() const { return 0; }
};

}  // namespace dem
