#pragma once
// The laboratory direct shear test on rigid boundaries (Kittu, Chapters 3-4): a cylindrical
// split box of two solid rings, boundary plates at top and bottom, a top cap under servo
// control to a constant normal stress, specimen preparation by pluviation from a tall
// cylinder, and shearing by moving the lower ring and bottom plate along x.
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lab/box_geometry.h"
#include "io/checkpoint.h"
#include "io/csv_writer.h"
#include "dem/material.h"
#include "lab/measurement.h"
#include "io/output.h"
#include "dem/simulation.h"

namespace dem {

struct DirectShearConfig {
  // Box (m).
  double diameter = 63.5e-3;
  double height = 31.75e-3;        // specimen height; the split plane is at height / 2
  double ring_gap = 0.0;           // opening between the rings
  double ring_wall = 10e-3;        // radial wall thickness of the rings
  double cap_clearance = 0.25e-3;  // radial clearance between cap plate and upper ring
  // Loading-frame compliance, acting while shearing (0: rigid, the baseline).
  // Lateral: the upper ring and the cap are held along x by a spring to the frame (the load
  // cell and its mounting) instead of rigidly; the upper box (mass upper_box_mass + cap_mass)
  // is a spring-mass-dashpot DOF with critical damping 2 sqrt(k m).
  double ring_lateral_stiffness = 0.0;  // N/m
  double upper_box_mass = 1.0;          // kg, upper ring and its frame parts (the cap's is added)
  // Vertical: a spring in series between the servo's actuator and the cap; the servo holds the
  // spring force at the target and the cap moves under the particles, the spring and a dashpot
  // 2 sqrt(k cap_mass) (critical).
  double frame_stiffness = 0.0;         // N/m
  std::string top_plate = "N", bottom_plate = "N";
  PlateSpec plate_defaults;        // rib sizes, sawtooth, F balls, STL (type ignored)
  // Particles.
  // A specimen from elsewhere (LIGGGHTS, LAMMPS, PFC exported): a LAMMPS data file
  // (io/data_file.h) whose spheres replace the poured cloud (empty: the specimen is poured
  // here from the cloud below). Its positions plus specimen_offset are taken in this box's
  // frame: axis at x = y = 0, the bottom plate's base face at z = 0.
  std::string specimen_data;
  Vec3 specimen_offset{};
  // Largest overlap accepted at the start, as a fraction of the (smaller) radius, between two
  // spheres of the file and between a sphere and a wall or glued ball of the box.
  double specimen_max_overlap = 0.05;
  // true: the spheres first settle under gravity (the pour phase with its criteria); false:
  // the cap comes down onto them at once (the consolidation phase).
  bool specimen_settle = false;
  // Data files of the specimen in the output folder: specimen.data when consolidated (beside
  // specimen.ckpt), sheared.data at the end of the run.
  bool write_data_consolidated = false, write_data_end = false;
  std::size_t n_particles = 29298;
  std::vector<double> diameters{1.19e-3, 1.59e-3, 1.98e-3};  // equal numbers (Table 4.1)
  std::uint64_t seed = 1;
  double cloud_height_factor = 5.0;  // cloud cylinder height / box diameter (Ch. 4)
  Material particle{"particle", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};  // Table 4.2
  Material box{"box", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};            // rings
  Material plate{"plate", 54.6e9, 0.3, 7780, 0.6, 0.0, 0.0};           // cap and bottom plate
  // Time integration (Time/...; gravity in m/s2, the Verlet skin in m with 0 for 0.3 x the
  // largest radius, the re-sort interval in steps with 0 for never).
  double time_step = 0.0, safety_factor = 0.2;
  ContactOptions contact;  // Time/contact model, its parameters, Time/rolling resistance
  Vec3 gravity{0.0, 0.0, -9.81};
  double skin = 0.0;
  int sort_interval = 1000;
  // Preparation.
  double preparation_friction = -1.0;  // inter-particle friction while pouring (<0: unchanged)
  // When the particle friction is restored: "cap" (the cap comes down) or "shear" (the
  // specimen consolidates with the preparation friction and is sheared with its own).
  std::string preparation_friction_until = "cap";
  double settle_time_max = 1.0;        // s
  double settle_kinetic_energy = 1e-9; // J per particle: settled below this
  double normal_stress = 50e3;         // Pa
  double consolidation_time = 0.02;    // s at the target stress before shearing
  double target_void_ratio = 0.0;      // shear only once e <= this (0: no target)
  // Layered spin (Kittu, Ch. 4): once the friction is restored, the lower, middle and upper
  // thirds of the specimen are spun about x, y and z at spin_rate for spin_time.
  double spin_time = 0.0;              // s (0: no spin)
  double spin_rate = 1e-2;             // rad/s
  double servo_gain = 0.3, servo_max_speed = 0.05;
  // Top cap: vertical translation under the servo; tilt about x and y "fixed" (the rigid
  // baseline), "free", or "spring" (rotational spring and dashpot per axis).
  std::string cap_tilt = "fixed";
  double cap_tilt_stiffness = 0.0;  // N m / rad (spring)
  double cap_tilt_damping = 0.0;    // N m s / rad (spring)
  double cap_mass = 0.5;            // kg; tilt inertia m (R^2 / 4 + t^2 / 12) of a disc
  double cap_thickness = 10e-3;     // m, for the inertia only
  // Particle-facing plate surfaces in the plate frame (lab/box_geometry.h) replacing the
  // generated ones, e.g. the FE surface of a compliant plate (empty: generated).
  TriangleMesh top_surface, bottom_surface;
  // Shearing.
  double shear_velocity = 0.01;        // m/s of the lower ring
  double shear_displacement = 8e-3;    // m, stop
  double record_interval = 0.05e-3;    // m of shear displacement between CSV rows
  double frame_interval = 0.5e-3;      // m of shear displacement between VTK frames
  std::vector<double> profile_at{1e-3, 2e-3, 4e-3};  // shear displacements (m) for displacement profiles
  double measurement_radius = 12e-3;   // measurement spheres (0: none)

  // Members added after the layout of the parameter hash was fixed: each that shapes the
  // trajectory is listed here as (entry, value), and enters the hash only where it differs
  // from its default, so that runs at the defaults keep their hash and their checkpoints
  // load (lab/direct_shear_checkpoint.cc). The linear model's stiffnesses count only with it.
  std::vector<std::pair<std::string, double>> hashed_additions() const {
    const ContactOptions d;
    const bool linear = contact.model == ContactModel::linear;
    return {{"Time/contact model", static_cast<double>(contact.model)},
            {"Time/linear normal stiffness", linear ? contact.normal_stiffness : d.normal_stiffness},
            {"Time/linear stiffness ratio", linear ? contact.stiffness_ratio : d.stiffness_ratio}};
  }
};

// An optional part of a direct shear run (the compliant boundary coupling): it adds CSV
// columns and VTK datasets to each frame, and state that checkpoints carry.
class DirectShearAddOn {
 public:
  virtual ~DirectShearAddOn() = default;
  virtual std::vector<std::string> csv_columns() const = 0;
  virtual std::vector<double> csv_values() const = 0;
  // Writes this frame's datasets into folder, names beginning with stem and ending with the
  // frame number; returns their paths relative to folder.
  virtual std::vector<std::string> write_frame(const std::string& folder, const std::string& stem,
                                               std::size_t frame) = 0;
  virtual std::string save_state() const = 0;
  virtual void load_state(const std::string& s) = 0;
  // The add-on's entries that shape the trajectory, as (entry, value) pairs with the value
  // in full precision. They enter the run's parameter hash and its checkpoints record them,
  // so that a restart with another value is refused naming the entry. None by default.
  virtual std::vector<std::pair<std::string, std::string>> parameters() const { return {}; }
};

// State of a run that a checkpoint must carry besides the simulation.
struct DirectShearState {
  int phase = 0;  // 0 pour, 1 consolidation, 2 shear, 3 done
  double phase_start_time = 0.0;
  double shear_start_x = 0.0;
  double next_record = 0.0, next_frame = 0.0;
  std::size_t next_profile = 0;
  double initial_void_ratio = 0.0;
  double cap_start_z = 0.0;
  // Consolidation: time since its start at which the cap first bore on the specimen (normal
  // stress at least a tenth of the target; < 0 while it has not), and the time it may last
  // (0: not yet set; the allowed time, or longer for a cap that bore late). Written only while
  // consolidating, after the cap bears, so other checkpoints keep their text.
  double bear_time = -1.0;
  double consolidation_limit = 0.0;
  // Loading-frame compliance while shearing (written only when used, so that runs without it
  // keep their checkpoint text): upper box x position and velocity, cap actuator position.
  bool has_upper_box = false, has_actuator = false;
  double upper_box_x = 0.0, upper_box_v = 0.0;  // m, m/s
  double actuator_z = 0.0;                      // m
  std::string serialise() const;
  static DirectShearState parse(const std::string& s);
};

class DirectShear {
 public:
  // Builds the box, the plates, the cloud and the simulation. Throws InputError naming the
  // parameter on bad input (plate that does not fit, particles that do not fit the cloud
  // cylinder, negative velocity, ...). With a distributed domain (dem/domain.h, under mpirun)
  // every process builds the same set-up and the simulation keeps its share of the spheres;
  // the measurements are reductions over the processes, the files are written by rank 0.
  explicit DirectShear(const DirectShearConfig& c, std::shared_ptr<Domain> domain = nullptr);
  // The simulation's step hook refers to this object.
  DirectShear(const DirectShear&) = delete;
  DirectShear& operator=(const DirectShear&) = delete;

  Simulation& simulation() { return *sim_; }
  const Simulation& simulation() const { return *sim_; }
  const DirectShearConfig& config() const { return cfg_; }
  DirectShearState& state() { return state_; }

  // Writes the mobile spheres in the LAMMPS data-file format (io/data_file.h; box frame, SI
  // units): what read back as DirectShearConfig::specimen_data gives the same spheres.
  void write_specimen_data(const std::string& path) const;
  // Changes the target normal stress (Pa), e.g. after loading a prepared specimen.
  void set_normal_stress(double sigma);
  // Loads a prepared specimen (specimen.ckpt of a run with the same box, plates and
  // particles) and then applies this configuration's friction coefficients (particles, box,
  // plates) and normal stress, so that one specimen can be sheared with other boundary
  // frictions. Returns nothing; throws InputError naming the file on a mismatch.
  void load_specimen(const std::string& path);
  // Writes a checkpoint archive of this run (io/checkpoint.h): the simulation (the upper box
  // among its bodies), the phase state, the displacement profile's reference, the output
  // counters (when given) and the add-on's state.
  void save_checkpoint(const std::string& path, const DemOutputState* output = nullptr) const;
  // Loads a checkpoint of this run (--restart); throws InputError with a one-line message
  // naming the file and what differs (corrupt, other particle count or parameters, ...).
  void load_checkpoint(const std::string& path);
  // What identifies this run's checkpoints: the hash of the parameters that shape the
  // trajectory and the particle count of the set-up.
  CheckpointIdentity identity() const;
  // Polled by run() at each pause of the step loop (as `stop`): when it returns true a
  // checkpoint is written and the run goes on (besides Checkpoint/interval minutes).
  void set_checkpoint_hook(std::function<bool()> f) { checkpoint_hook_ = std::move(f); }
  // Registers the add-on; its parameters() join the parameter hash (a run without one keeps
  // the hash of the configuration alone).
  void set_add_on(std::shared_ptr<DirectShearAddOn> a);

  // Indices of the rigid bodies and plate walls in simulation(), for couplings.
  std::size_t cap_body() const { return b_cap_; }
  std::size_t lower_body() const { return b_lower_; }
  std::size_t cap_wall() const { return w_cap_; }
  std::size_t bottom_wall() const { return w_bottom_; }
  // Walls of the box, for output.
  TriangleMesh preview_geometry() const;

  // Box area pi D^2/4 (as the inscribed polygon of the rings) (m2).
  double area() const { return area_; }
  // Void ratio as the lab computes it: box volume between the plates minus plate projections,
  // over the volume of the (mobile) particles.
  double void_ratio() const;
  double cap_height() const;        // height of the cap plate's base face (m)
  double shear_displacement() const;  // lower ring displacement since shearing began (m)
  double normal_stress() const;     // force of the particles on the cap / area (Pa)
  double shear_force() const;       // x-force on upper ring + cap (N)
  // Displacement of the upper box along x since shearing began (m; 0 with a rigid frame).
  double upper_box_displacement() const;
  // Compression z_cap - z_actuator of the vertical frame spring (m; 0 with a rigid frame).
  double frame_compression() const;
  // The upper box (upper ring, spring-mounted along x with Box/ring lateral stiffness > 0,
  // else held in place): one of simulation()'s bodies, updated after the cap and
  // checkpointed with the simulation.
  const RigidBody& upper_box() const { return *upper_; }
  double corrected_area() const;    // ASTM D3080 overlap area of the two halves (m2)
  double inertial_number() const;   // I = gamma_dot d50 sqrt(rho / sigma_n)
  std::size_t n_mobile() const { return n_mobile_; }
  // Counts particles outside the box (beyond one largest diameter); throws SimulationError
  // naming the count and one id when any is found.
  void check_containment() const;
  // True when the highest particle rests on the bed: it touches (within 2 % of its radius)
  // another particle or the bottom plate. A particle still in flight above the bed (a late
  // rebound from the top of a tall cloud) makes it false, so the pour does not end, and the
  // cap is not placed, above a bed that one particle's ballistic arc makes look taller.
  bool top_particle_rests() const;

  // Runs the phases to the end, writing output into `folder`. `stop` is polled every
  // ~1000 steps: when it returns true a checkpoint is written and the function returns
  // false. A checkpoint is also written every checkpoint_minutes of wall-clock time.
  bool run(const std::string& folder, const OutputParameters& out, double checkpoint_minutes,
           const std::function<bool()>& stop, std::ostream& log, bool restarted);

  static const std::vector<std::string>& csv_columns();
  // The row of csv_columns() for the present state.
  std::vector<double> csv_row() const;
  // Positions by particle id when the shear began (the displacement profiles' reference).
  const std::vector<Vec3>& profile_reference() const { return profile_reference_; }
  double bottom_face() const { return z_bottom_face_; }  // height of the bottom plate's base face (m)

 private:
  // The phases of run() (lab/direct_shear_phases.cc); Run holds the run's collaborators.
  struct Run;
  static constexpr std::uint8_t kLowerTag = 1, kCapTag = 2;  // fixed-particle tags of glued balls
  static constexpr int kPhasePour = 0, kPhaseConsolidate = 1, kPhaseShear = 2, kPhaseDone = 3;

  // Set-up (lab/direct_shear_build.cc): the grain sizes, plates, particles, materials,
  // simulation, walls and bodies, in this order.
  void build_box(std::shared_ptr<Domain> domain);
  void size_grains(const ParticleData& from_file);
  double make_plates(const ParticleData& from_file);
  ParticleData make_particles(ParticleData from_file) const;
  MaterialTable make_materials();
  void add_glued_balls(ParticleData& p);
  void make_simulation(ParticleData p, MaterialTable mt, std::shared_ptr<Domain> domain);
  void add_walls();
  void add_bodies(double cap_park);
  ParticleData read_specimen() const;
  void check_specimen_in_box(const ParticleData& p) const;

  // The phases (lab/direct_shear_phases.cc).
  void begin_run(Run& r, bool restarted);
  std::size_t plan_steps(Run& r) const;
  void advance(Run& r, std::size_t n);
  void pour_step(Run& r);
  void consolidation_step(Run& r);
  void spin_layers();
  void end_consolidation(Run& r);
  void shear_step(Run& r);
  void report_progress(Run& r) const;
  void start_consolidation(std::ostream& log);
  void start_shear(std::ostream& log);
  void set_cap_tilt();
  void check_frame() const;
  void start_frame();
  void restore_frame();
  void load_upper_box(Simulation& sim);
  void drive_cap(Simulation& sim);

  // Checkpoints (lab/direct_shear_checkpoint.cc).
  std::uint64_t compute_parameter_hash() const;
  // After a parameter-hash mismatch of the checkpoint at path: the add-on entries that
  // differ between it and this run (empty when they agree or the file does not say).
  std::string add_on_differences(const std::string& path) const;

  DirectShearConfig cfg_;
  DirectShearState state_;
  std::unique_ptr<Simulation> sim_;
  PlateGeometry top_, bottom_;
  double area_ = 0.0, z_bottom_face_ = 0.0, projection_volume_ = 0.0;
  std::size_t w_bottom_ = 0, w_lower_ = 0, w_upper_ = 0, w_column_ = 0, w_cap_ = 0;
  std::size_t b_lower_ = 0, b_cap_ = 0;
  RigidBody* upper_ = nullptr;  // the upper box, a body of sim_
  int m_particle_ = 0, m_box_ = 0, m_plate_ = 0;
  std::size_t n_mobile_ = 0;
  double d50_ = 0.0, d_max_ = 0.0, d_min_ = 0.0;
  std::vector<Vec3> profile_reference_;
  std::uint64_t parameter_hash_ = 0;
  std::string specimen_hash_;  // a specimen from a file: its spheres as placed, for the hash
  std::uint64_t n_setup_particles_ = 0;
  DemOutputState output_state_;   // of the checkpoint loaded (--restart)
  bool has_output_state_ = false;
  std::function<bool()> checkpoint_hook_;
  std::shared_ptr<DirectShearAddOn> add_on_;
};

// ASTM D3080 corrected area of two circles of diameter D offset by s:
// A = D^2/2 (theta - sin theta cos theta), cos theta = s / D.
double overlap_area(double diameter, double offset);

}  // namespace dem
