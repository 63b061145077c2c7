#pragma once
// The DEM time stepper: velocity Verlet for translation and rotation, gravity, particle and
// wall contacts, neighbour list upkeep with periodic re-sorting by cell.
#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "dem/contact_law.h"
#include "dem/contact_record.h"
#include "dem/domain.h"
#include "dem/material.h"
#include "dem/neighbor_list.h"
#include "dem/particles.h"
#include "dem/rigid_body.h"
#include "dem/walls.h"

namespace dem {

struct SimulationSettings {
  double dt = 0.0;                  // time step (s), chosen with choose_time_step
  Vec3 gravity{0.0, 0.0, -9.81};    // (m/s2)
  double skin = 0.0;                // Verlet skin (m); 0 picks 0.3 x the largest radius
  int sort_interval = 1000;         // re-sort particles by cell at the first build after
                                    // this many steps (0: never)
  ContactOptions contact;
};

struct StepStatistics {
  std::size_t pair_contacts = 0;  // particle-particle contacts (all processes)
  std::size_t wall_contacts = 0;  // particle-wall contacts (all processes)
};

class Simulation {
 public:
  Simulation(ParticleData particles, MaterialTable materials, const SimulationSettings& s);
  // Distributed over the processes of `domain` (dem/domain.h): every process passes the same
  // particles (the whole specimen) and keeps its share; walls, bodies and hooks are added on
  // every process alike. With a one-process domain this is the serial simulation, bit for bit.
  Simulation(ParticleData particles, MaterialTable materials, const SimulationSettings& s,
             std::shared_ptr<Domain> domain);

  Domain& domain() { return *domain_; }
  const Domain& domain() const { return *domain_; }
  // Particles owned by all processes together.
  std::size_t n_particles_global() const { return n_global_; }

  ParticleData& particles() { return p_; }
  const ParticleData& particles() const { return p_; }
  const MaterialTable& materials() const { return materials_; }
  // Changes a pair's sliding friction during the run.
  void set_pair_friction(int i, int j, double mu) { materials_.set_friction_now(i, j, mu); }
  const SimulationSettings& settings() const { return settings_; }
  const NeighborList& neighbor_list() const { return nlist_; }

  // Adds a wall and returns its index.
  std::size_t add_wall(std::unique_ptr<Wall> w);
  Wall& wall(std::size_t k) { return *walls_.at(k); }
  const Wall& wall(std::size_t k) const { return *walls_.at(k); }
  std::size_t n_walls() const { return walls_.size(); }

  // Adds a rigid body (its walls must already be added) and returns its index. Bodies are
  // updated after every force computation, in the order added.
  std::size_t add_body(std::unique_ptr<RigidBody> b);
  RigidBody& body(std::size_t k) { return *bodies_.at(k); }
  const RigidBody& body(std::size_t k) const { return *bodies_.at(k); }
  std::size_t n_bodies() const { return bodies_.size(); }

  // Adds a function called at the end of every step, after the force computation and the
  // rigid bodies' update (e.g. a boundary coupling); hooks are not saved in checkpoints.
  void add_step_hook(std::function<void(Simulation&)> f) { hooks_.push_back(std::move(f)); }

  // Computes the initial forces; called by the first step() if not called before.
  void setup();
  // One velocity-Verlet step.
  void step();
  // n_steps steps; state afterwards is identical to n_steps calls of step().
  void run(std::size_t n_steps);

  double time() const { return time_; }
  std::size_t step_count() const { return step_; }
  double dt() const { return settings_.dt; }

  const StepStatistics& statistics() const { return stats_; }
  // Mean coordination number 2 C / N over all particles (C: particle-particle contacts).
  double coordination_number() const;

  // Asks the next force computation to record every contact (for force-network output).
  // Distributed, each process records the contacts of its own particles (a pair with a ghost
  // by the process of the lower id).
  void request_contact_records() { record_next_ = true; }
  const std::vector<ContactForceRecord>& contact_records() const { return records_; }

  // Distributed output. Collective: every process's owned particles (in the order of the
  // ids) and contact records, on rank 0; elsewhere empty. Serial: a copy of the particles
  // and the records.
  ParticleData gather_particles() const;
  std::vector<ContactForceRecord> gather_contact_records() const;
  // Sums over the processes (serial: the local values).
  double kinetic_energy() const;
  double total_mass() const;

  // Forces the next step to rebuild the neighbour list (e.g. after particles were added).
  void invalidate_neighbor_list() { force_rebuild_ = true; }
  // Checks for NaN or infinite state; throws SimulationError naming the particle.
  void check_state() const;

  // Writes the complete state (particles, neighbour list and history, walls, bodies, time,
  // the friction table as changed during the run) to out. A simulation built with the same
  // configuration that reads it with load_state continues bit for bit as if it had not been
  // interrupted. The checkpoint archive around it (checksum, identity, atomic write) is
  // io/checkpoint.h's.
  void save_state(std::ostream& out) const;
  // Throws InputError saying what differs if the state is truncated or does not match this
  // set-up (time step, particle count, walls, bodies, neighbour list, materials).
  void load_state(std::istream& in);
  // The portable state (what save_state writes when distributed): restarts on any number of
  // processes, one included, continuing to round-off (the lists are rebuilt at the restart).
  // Collective; only rank 0 writes to out.
  void save_state_portable(std::ostream& out) const;

 private:
  void rebuild_lists();
  bool sort_due() const;
  void rebuild_lists_distributed();
  void build_from_payload(ParticlePayload& payload);
  void load_state_portable(std::istream& in);
  void save_walls_bodies_materials(std::ostream& out) const;
  void load_walls_bodies_materials(std::istream& in);
  void load_clock(std::istream& in);
  void pack_history(ParticlePayload& payload) const;
  void unpack_history(const ParticlePayload& payload);
  void reduce_loads(std::size_t local_pair_contacts, std::size_t ghost_pair_contacts,
                    std::size_t wall_contacts);
  void finish_step(double max_displacement2);
  void compute_forces();
  template <bool kRolling, bool kRecord>
  void pair_forces();

  ParticleData p_;
  MaterialTable materials_;
  SimulationSettings settings_;
  NeighborList nlist_;
  std::vector<std::unique_ptr<Wall>> walls_;
  std::vector<std::unique_ptr<RigidBody>> bodies_;
  std::vector<std::function<void(Simulation&)>> hooks_;
  std::shared_ptr<Domain> domain_;
  std::size_t n_global_ = 0;
  std::vector<double> load_buffer_;  // wall loads being reduced
  std::vector<ContactForceRecord> records_;
  std::vector<std::uint32_t> hit_buffer_;  // touching neighbours of one particle
  std::vector<double> pair_batch_;            // touching pairs gathered for the contact law
  std::vector<std::uint32_t> pair_batch_index_;  // their particles i, j and pair slots
  StepStatistics stats_;
  double time_ = 0.0;
  std::size_t step_ = 0;
  std::size_t last_sort_step_ = 0;
  bool initialised_ = false;
  bool record_next_ = false;
  bool force_rebuild_ = true;
};

double default_skin(const ParticleData& p);

}  // namespace dem
