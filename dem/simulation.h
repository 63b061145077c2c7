#pragma once
// The DEM time stepper: velocity Verlet for translation and rotation, gravity, particle and
// wall contacts, neighbour list upkeep with periodic re-sorting by cell; the step runs as
// named phases, each with a hook point (StepPhase).
#include <array>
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

// The phases of one step, in the order they run (docs/architecture.md, "The time step").
// Each phase has a hook point: the functions added with add_hook(phase, f) run right after
// the phase's own work, in the order they were added. Hooks run in step() and run() only,
// not in setup() (the initial force computation).
enum class StepPhase : int {
  initial_integrate,  // half kicks and drift of the owned particles; time and step count
                      // advanced (a hook that moves particles must invalidate_neighbor_list)
  wall_motion,        // every wall advanced by its velocity
  neighbours,         // the rebuild decision and the build, or (distributed) the ghost refresh
  force_clear,        // gravity on the owned particles, the ghosts' forces cleared
  pair_forces,        // particle-particle contacts
  wall_forces,        // particle-wall contacts and the walls' loads
  load_reduction,     // distributed: the walls' loads and the contact counts summed over the
                      // processes (serial: nothing); forces and loads are final from here
  body_update,        // the simulation's rigid bodies, in the order added (update_body)
  coupling,           // boundary couplings that read the loads and set the bodies'
                      // deformation (an FE plate, lab/compliant_boundary.cc)
  end_of_step,        // the procedure's per-step work (add_step_hook); the velocities are
                      // v(t + dt/2): the closing half kick runs fused into the next step's
                      // initial integrate (and at the end of run())
};
inline constexpr std::size_t kStepPhases = 10;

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
  // updated after every force computation, in the order added (phase body_update).
  std::size_t add_body(std::unique_ptr<RigidBody> b);
  RigidBody& body(std::size_t k) { return *bodies_.at(k); }
  const RigidBody& body(std::size_t k) const { return *bodies_.at(k); }
  std::size_t n_bodies() const { return bodies_.size(); }

  // The body update of body b (one the simulation owns, or one it does not, such as a body
  // driven by a hook): advance (if advance), then the load of the last force computation
  // (body_load) and the velocities of the next step, then the kinematics handed to its walls
  // and glued particles (body_links).
  void update_body(RigidBody& b, bool advance);
  BodyLoad body_load(const RigidBody& b) const;
  BodyLinks body_links() { return {walls_, p_, settings_.dt}; }

  // Adds f to the hook point of `phase`, after the functions added there before. Hooks are
  // not saved in checkpoints; a hook must not add hooks to its own phase.
  void add_hook(StepPhase phase, std::function<void(Simulation&)> f) {
    hooks_[static_cast<std::size_t>(phase)].push_back(std::move(f));
  }
  // The end-of-step hook point: add_hook(StepPhase::end_of_step, f).
  void add_step_hook(std::function<void(Simulation&)> f) { add_hook(StepPhase::end_of_step, std::move(f)); }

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
  // ids) and contact records (with walls_only, the wall contacts' only), on rank 0; elsewhere
  // empty. Serial: a copy of the particles and the records.
  ParticleData gather_particles() const;
  std::vector<ContactForceRecord> gather_contact_records(bool walls_only = false) const;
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
  // set-up (time step, particle count, walls, bodies, neighbour list, materials). Reads
  // either state: the portable one on any number of processes, a serial one bit for bit on
  // one process and, distributed, to round-off (each process keeps its share of it).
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
  // order: particle i's record is record (*order)[i] of the payload (null: record i).
  void unpack_history(const ParticlePayload& payload, const std::vector<std::uint32_t>* order = nullptr);
  void reduce_loads(std::size_t local_pair_contacts, std::size_t ghost_pair_contacts,
                    std::size_t wall_contacts, bool detail);
  void finish_step(double max_displacement2);
  void compute_forces(bool hooks);
  template <typename Law>
  void pair_forces_of(const Law& law);
  template <typename Law, bool kRolling, bool kRecord>
  void pair_forces(const Law& law);
  void run_hooks(StepPhase phase) {
    auto& h = hooks_[static_cast<std::size_t>(phase)];
    if (!h.empty()) call_hooks(h);
  }
  void call_hooks(std::vector<std::function<void(Simulation&)>>& hooks);

  ParticleData p_;
  MaterialTable materials_;
  SimulationSettings settings_;
  NeighborList nlist_;
  std::vector<std::unique_ptr<Wall>> walls_;
  std::vector<std::unique_ptr<RigidBody>> bodies_;
  std::array<std::vector<std::function<void(Simulation&)>>, kStepPhases> hooks_;
  std::shared_ptr<Domain> domain_;
  std::size_t n_global_ = 0;
  std::vector<double> load_buffer_;  // wall loads being reduced
  // Distributed: each body's glued-particle load, summed over the processes with the wall
  // loads (one reduction), valid from that reduction to the end of the step.
  struct GluedLoad {
    bool valid = false;
    Vec3 reference, force, moment;  // moment about reference (the body's position then)
  };
  std::vector<GluedLoad> glued_;
  void add_local_glued(const RigidBody& b, Vec3& f, Vec3& m) const;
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
