#include "scenarios/direct_shear/direct_shear_parameters.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "dem/errors.h"
#include "io/number_format.h"
#include "io/resources.h"
#include "scenarios/common/parameter_table.h"

namespace scenarios {

namespace {

namespace P = dealii::Patterns;
using dem::DirectShearConfig;
using namespace scenarios::parameter_table;

// A member of the plates' common specification.
template <class T>
std::function<Field(DirectShearConfig&)> plate(T dem::PlateSpec::*m) {
  return [m](DirectShearConfig& c) -> Field { return &(c.plate_defaults.*m); };
}

// A relative path in the parameter file is taken from the file's folder.
void from_prm_dir(std::string& path, const std::string& prm_dir) {
  if (!path.empty() && path.front() != '/') path = prm_dir + path;
}

// The apparatus: box, plates, particles, preparation, shear, cap.
const std::vector<Entry<DirectShearConfig>>& apparatus_table() {
  using C = DirectShearConfig;
  static const std::vector<Entry<C>> t = {
      {"Box", "diameter", member(&C::diameter), real(1e-4, 10), "Inner diameter D of the split box (m)."},
      {"Box", "specimen height", member(&C::height), real(1e-4, 10), "Specimen height H; the rings split at H/2 (m)."},
      {"Box", "ring gap", member(&C::ring_gap), real(0, 1), "Opening between the two rings (m)."},
      {"Box", "cap clearance", member(&C::cap_clearance), real(0, 0.01),
       "Radial clearance between cap plate and ring (m)."},
      {"Box", "ring lateral stiffness", member(&C::ring_lateral_stiffness), real(),
       "Lateral stiffness of the load cell and its mounting that hold the upper ring and the cap "
       "along x while shearing (N/m, >= 0; 0: held rigidly). Under the shear force F the upper box "
       "moves u = F / k along +x; critically damped (docs/user_guide.md)."},
      {"Box", "upper box mass", member(&C::upper_box_mass), real(1e-6, 1e6),
       "Mass of the upper ring and the frame parts moving with it (kg; the cap's mass is added); "
       "used with ring lateral stiffness > 0."},
      {"Box", "ring segments", plate(&dem::PlateSpec::segments), integer(8, 4096),
       "Facets around the rings and the plate discs (sides of the inscribed polygon; the box area "
       "is the polygon's). The sagitta R (1 - cos(pi / n)) is 9.6 um at 128 for R = 31.75 mm; "
       "multiples of 4 keep the box symmetric about x and y."},
      {"Plates", "top", member(&C::top_plate), text(), "Top plate: N, R1.5, R4.8, T1.5, T4.8, S, F or STL."},
      {"Plates", "bottom", member(&C::bottom_plate), text(), "Bottom plate: N, R1.5, R4.8, T1.5, T4.8, S, F or STL."},
      {"Plates", "rib width", plate(&dem::PlateSpec::rib_width), real(1e-5, 0.1),
       "Rib width of R and T plates (m; assumed, see docs/geometry.md)."},
      {"Plates", "rib height R", plate(&dem::PlateSpec::rib_height_r), real(1e-5, 0.1), "Rib height of R plates (m; assumed)."},
      {"Plates", "rib height T", plate(&dem::PlateSpec::rib_height_t), real(1e-5, 0.1), "Rib height of T plates (m; assumed)."},
      {"Plates", "sawtooth base", plate(&dem::PlateSpec::sawtooth_base), real(1e-5, 0.1),
       "Tooth base of S plates along x (m; Ch. 3: 3 mm)."},
      {"Plates", "sawtooth height", plate(&dem::PlateSpec::sawtooth_height), real(1e-5, 0.1),
       "Tooth height of S plates (m; Ch. 3: 1.5 mm)."},
      {"Plates", "stl file", plate(&dem::PlateSpec::stl_path), text(),
       "STL file of an STL plate (plate frame: axis at x = y = 0, base at z = 0)."},
      {"Plates", "stl scale", plate(&dem::PlateSpec::stl_scale), real(1e-9, 1e9), "Factor from STL units to metres."},
      {"Particles", "number", member(&C::n_particles), integer(1, 100000000),
       "Number of spheres (equal numbers of each diameter)."},
      {"Particles", "diameters", member(&C::diameters), list_of(1e-7, 1), "Sphere diameters (m).", "m", 1e-7, 1},
      {"Particles", "seed", member(&C::seed), integer(0), "Random seed of the cloud."},
      {"Particles", "cloud height factor", member(&C::cloud_height_factor), real(0.1, 100),
       "Height of the cloud cylinder over the box diameter (Ch. 4: 5)."},
      {"Preparation", "normal stress", member(&C::normal_stress), real(1, 1e8),
       "Normal stress sigma_n of the servo-controlled cap (Pa)."},
      {"Preparation", "preparation friction", member(&C::preparation_friction), real(-1, 10),
       "Inter-particle friction while pouring, restored when the cap comes down (-1: unchanged)."},
      {"Preparation", "preparation friction until", member(&C::preparation_friction_until), selection("cap|shear"),
       "When the particle friction is restored: cap (when the cap comes down) or shear (the specimen "
       "consolidates with the preparation friction, so a high one keeps it loose, and is sheared with "
       "its own)."},
      {"Preparation", "settle time max", member(&C::settle_time_max), real(0, 1e3),
       "Longest pour before the cap is lowered anyway (s)."},
      {"Preparation", "settle kinetic energy", member(&C::settle_kinetic_energy), real(0, 1),
       "Settled when the kinetic energy per particle is below this (J) and the highest particle rests on the bed."},
      {"Preparation", "consolidation time", member(&C::consolidation_time), real(0, 1e3),
       "Time under the cap at sigma_n before shearing (s)."},
      {"Preparation", "target void ratio", member(&C::target_void_ratio), real(0, 10),
       "Shear only once the void ratio (from the box boundaries) is at most this; the "
       "run stops with an error if consolidation ends above it (0: no target)."},
      {"Preparation", "spin time", member(&C::spin_time), real(0, 1e3),
       "Layered spin densification (Kittu, Ch. 4): after the friction is restored, "
       "the lower, middle and upper thirds are spun about x, y and z for this long (s; 0: off)."},
      {"Preparation", "spin rate", member(&C::spin_rate), real(0, 1e6), "Angular velocity of the layered spin (rad/s)."},
      {"Preparation", "servo gain", member(&C::servo_gain), real(1e-6, 0.999),
       "Fraction of the force error corrected per step (-)."},
      {"Preparation", "servo max speed", member(&C::servo_max_speed), real(1e-9, 10), "Speed limit of the cap (m/s)."},
      {"Shear", "velocity", member(&C::shear_velocity), real(), "Speed of the lower ring along +x (m/s; must be positive)."},
      {"Shear", "displacement", member(&C::shear_displacement), real(), "Shear displacement at which the run stops (m)."},
      {"Shear", "record interval", member(&C::record_interval), real(1e-9, 1), "Shear displacement between CSV rows (m)."},
      {"Shear", "frame interval", member(&C::frame_interval), real(1e-9, 1), "Shear displacement between VTK frames (m)."},
      {"Shear", "profiles at", member(&C::profile_at), text(),
       "Shear displacements for incremental displacement profiles (m).", "m", 0, 10},
      {"Shear", "measurement radius", member(&C::measurement_radius), real(0, 1),
       "Radius of the five measurement spheres (m; 0: none)."},
      {"Cap", "tilt", member(&C::cap_tilt), selection("fixed|free|spring"),
       "Tilt of the top cap about x and y: fixed (rigid baseline), free, or a rotational spring."},
      {"Cap", "tilt stiffness", member(&C::cap_tilt_stiffness), real(0, 1e12),
       "Rotational spring stiffness per axis (N m/rad; tilt = spring)."},
      {"Cap", "tilt damping", member(&C::cap_tilt_damping), real(0, 1e12),
       "Rotational damping per axis (N m s/rad; tilt = spring)."},
      {"Cap", "mass", member(&C::cap_mass), real(1e-6, 1e3),
       "Cap mass (kg); the tilt inertia is that of a disc of the cap's diameter."},
      {"Cap", "thickness", member(&C::cap_thickness), real(1e-4, 1), "Cap thickness for the tilt inertia (m)."},
      {"Cap", "frame stiffness", member(&C::frame_stiffness), real(),
       "Vertical stiffness of the loading frame between the servo actuator and the cap while "
       "shearing (N/m, >= 0; 0: the servo moves the cap directly). The servo holds the spring "
       "force at the target; the cap (Cap/mass) moves under the particles and the spring, "
       "critically damped (docs/user_guide.md)."},
      {"Specimen", "data file", member(&C::specimen_data), text(),
       "A specimen prepared elsewhere (LIGGGHTS, LAMMPS, PFC exported): a LAMMPS data file, atom_style "
       "sphere or granular (id type diameter density x y z, optional Velocities id vx vy vz wx wy wz; "
       ".gz read as such; SI units), sheared instead of a specimen poured here (empty: poured). Every "
       "sphere takes Materials/particle except its density; the Particles entries are then not used."},
      {"Specimen", "max overlap fraction", member(&C::specimen_max_overlap), real(0, 1),
       "Largest overlap accepted in the file, as a fraction of the radius (of the smaller sphere): "
       "between spheres and between a sphere and the rings, the bottom plate or its glued balls."},
  };
  return t;
}

// The compliant boundary (Boundary/model = compliant).
const std::vector<Entry<coupling::CompliantSettings>>& boundary_table() {
  using S = coupling::CompliantSettings;
  static const std::vector<Entry<S>> t = {
      {"Boundary", "thickness", member(&S::thickness), real(-1, 1), "Plate thickness below the particle face (m, > 0)."},
      {"Boundary", "cell size", member(&S::cell_size), real(0, 1),
       "Largest FE cell edge in the plate plane (m; a flat disc is refined until no edge exceeds it; 0: "
       "automatic, the plate diameter / 20)."},
      {"Boundary", "layers", member(&S::layers), integer(1, 64), "FE cells through the thickness."},
      {"Boundary", "degree", member(&S::degree), integer(1, 2), "FE polynomial degree."},
      {"Boundary", "coupling interval", member(&S::interval), integer(1, 100000),
       "DEM steps per FE solve (sub-cycling ratio); checked against the stability limit."},
      {"Boundary", "mesh file", member(&S::mesh_file), text(), "Optional Gmsh .msh volume mesh of the plates (plate frame)."},
      {"Boundary", "divergence fraction", member(&S::divergence_fraction), real(0, 100),
       "Stop the run (keeping the last checkpoint) once a plate's FE displacement exceeds this "
       "fraction of the thickness: a diverged coupled solution or a plate far too soft (> 0)."},
  };
  return t;
}

// Checkpoints, testing points and the analysis.
const std::vector<Entry<RunInputs>>& run_table() {
  using R = RunInputs;
  static const std::vector<Entry<R>> t = {
      {"Checkpoint", "interval minutes", member(&R::ckpt_minutes), real(0, 1e6),
       "Wall-clock minutes between checkpoints (0: only at the end and on a signal)."},
      {"Checkpoint", "stop at step", member(&R::stop_text), text(),
       "Stop with a checkpoint once a listed point is reached, as on SIGTERM (for testing "
       "restarts): a comma-separated list of steps N or points N steps into a phase, "
       "pour+N, consolidation+N, shear+N; a run or a --restart stops at the first point "
       "after the step it starts from (0 or empty: never)."},
      {"Checkpoint", "at steps", member(&R::ckpt_text), text(),
       "Also write the checkpoint (and go on) at each listed point (as in stop at step)."},
      {"Checkpoint", "kill at step", member(&R::kill_text), text(),
       "For testing restarts after a crash: the process kills itself with SIGKILL (no "
       "checkpoint, no flush) at each listed point (as in stop at step) if it started "
       "before the point of Checkpoint/at steps ahead of it in the same phase (so the "
       "restart from that checkpoint goes on)."},
      {"Checkpoint", "specimen", member(&R::specimen), text(),
       "A prepared specimen (specimen.ckpt of an earlier run with the same box, plates and particles) to shear "
       "instead of preparing one."},
      {"Analysis", "normal stresses", member(&R::stresses), text(), "Normal stresses of --mohr-coulomb (Pa).", "Pa", 1, 1e9},
      {"Analysis", "lab table", member(&R::lab_table), text(),
       "Lab table CSV (default: data/lab_tables.csv of the source tree)."},
  };
  return t;
}

// The entries that are no member's: selections that set flags, and the offset vector.
void declare_choices(dealii::ParameterHandler& prm) {
  const DirectShearConfig d;
  const coupling::CompliantSettings b;
  prm.enter_subsection("Specimen");
  prm.declare_entry("offset", shortest(d.specimen_offset.x) + ", " + shortest(d.specimen_offset.y) + ", " +
                                  shortest(d.specimen_offset.z),
                    P::Anything(),
                    "Added to the file's positions to place the spheres in the box frame: axis at x = y = 0, the "
                    "bottom plate's base face at z = 0 (m; three numbers).");
  prm.declare_entry("start", d.specimen_settle ? "settle" : "consolidation", P::Selection("consolidation|settle"),
                    "consolidation: the cap comes down onto the file's spheres at once; settle: they first settle "
                    "under gravity, as at the end of a pour (Preparation/settle entries).");
  prm.declare_entry("write data",
                    d.write_data_consolidated ? (d.write_data_end ? "both" : "consolidated") : (d.write_data_end ? "end" : "none"),
                    P::Selection("none|consolidated|end|both"),
                    "Write the specimen as a LAMMPS data file into the output folder: specimen.data when "
                    "consolidated (beside specimen.ckpt), sheared.data at the end of the run, or both.");
  prm.leave_subsection();
  prm.enter_subsection("Boundary");
  prm.declare_entry("model", "rigid", P::Selection("rigid|compliant"),
                    "rigid: the plates are rigid meshes (baseline); compliant: deal.II elastic plates "
                    "whose FE surface is the plate wall (docs/coupling.md).");
  prm.declare_entry("plates", b.top ? (b.bottom ? "both" : "top") : "bottom", P::Selection("both|top|bottom"),
                    "Which plates are compliant.");
  prm.declare_entry("plate material", b.material.name, P::Selection("rigid|steel|aluminium|gypsum|photopolymer|custom"),
                    "FE plate material: steel 200 GPa / 0.3, aluminium 70 GPa / 0.33, printed gypsum "
                    "2900 MPa / 0.27 / 1600 kg/m3, photopolymer 2000 MPa / 0.38, custom (give E and nu). "
                    "The particle-plate contact uses this E and nu too.");
  // Markers, not values: 0 and -2 take the named material's E and nu.
  prm.declare_entry("Young's modulus", "0", P::Double(0, 1e15), "FE plate E (Pa); 0 takes the named material's.");
  prm.declare_entry("Poisson's ratio", "-2", P::Double(-10, 10), "FE plate nu, in (-1, 0.5); -2 takes the named material's.");
  prm.leave_subsection();
}

// Specimen subsection: a specimen from a data file and the data files written. The Particles
// entries that shape the poured cloud are refused with a data file (they would be ignored).
void parse_specimen(dealii::ParameterHandler& prm, const std::string& prm_dir, const std::string& file,
                    DirectShearConfig& c) {
  const std::string where = file.empty() ? std::string("defaults") : file;
  from_prm_dir(c.specimen_data, prm_dir);
  prm.enter_subsection("Specimen");
  const std::vector<double> offset = dem::parse_number_list(prm.get("offset"), "Specimen/offset", file, "m", -1e4, 1e4);
  if (offset.size() != 3)
    throw dem::InputError(where + ": Specimen/offset = '" + prm.get("offset") + "' has " + std::to_string(offset.size()) +
                          " numbers; allowed: three (x, y, z in m)");
  c.specimen_offset = {offset[0], offset[1], offset[2]};
  c.specimen_settle = prm.get("start") == "settle";
  const std::string write = prm.get("write data");
  c.write_data_consolidated = write == "consolidated" || write == "both";
  c.write_data_end = write == "end" || write == "both";
  prm.leave_subsection();
  const DirectShearConfig d;
  if (c.specimen_data.empty()) return;
  for (const auto& [set, entry] : {std::pair{c.n_particles != d.n_particles, "number"},
                                   std::pair{c.diameters != d.diameters, "diameters"}, std::pair{c.seed != d.seed, "seed"},
                                   std::pair{c.cloud_height_factor != d.cloud_height_factor, "cloud height factor"}})
    if (set)
      throw dem::InputError(where + ": Particles/" + entry + " is set, but the spheres come from Specimen/data file = '" +
                            c.specimen_data + "': remove the entry (allowed: its default)");
}

DirectShearConfig parse_apparatus(dealii::ParameterHandler& prm, const std::string& prm_dir, const std::string& file) {
  DirectShearConfig c;
  dem::TimeParameters time;
  time.parse_parameters(prm);
  c.time_step = time.time_step;
  c.safety_factor = time.safety_factor;
  c.contact = time.contact;
  c.gravity = time.gravity;
  c.skin = time.skin;
  c.sort_interval = time.sort_interval;
  // The run ends with the shear (Shear/displacement), not at a simulated time.
  if (time.end_time != dem::TimeParameters{}.end_time)
    throw dem::InputError(file + ": Time/end time = " + dem::format_number(time.end_time, 6) +
                          " is not used by direct_shear, whose run ends when Shear/displacement is "
                          "reached: remove the entry (allowed: its default)");
  c.particle = dem::MaterialParameters::parse_parameters(prm, "particle");
  c.box = dem::MaterialParameters::parse_parameters(prm, "box");
  c.plate = dem::MaterialParameters::parse_parameters(prm, "plate");
  parse_table(prm, apparatus_table(), c, file);
  from_prm_dir(c.plate_defaults.stl_path, prm_dir);
  parse_specimen(prm, prm_dir, file, c);
  return c;
}

// Boundary subsection: empty when the model is rigid.
std::optional<coupling::CompliantSettings> parse_boundary(dealii::ParameterHandler& prm, const std::string& prm_dir,
                                                          const std::string& file) {
  prm.enter_subsection("Boundary");
  const bool rigid = prm.get("model") == "rigid";
  const std::string name = prm.get("plate material"), plates = prm.get("plates");
  const double youngs = prm.get_double("Young's modulus"), poisson = prm.get_double("Poisson's ratio");
  prm.leave_subsection();
  if (rigid) return std::nullopt;
  coupling::CompliantSettings s;
  const std::string where = file.empty() ? std::string("defaults") : file;
  if (name == "custom") {
    s.material = fem::ElasticMaterial::named("steel");
    s.material.name = "custom";
  } else {
    s.material = fem::ElasticMaterial::named(name);
  }
  if (youngs > 0.0) s.material.youngs_modulus = youngs;
  if (poisson != -2.0) s.material.poisson_ratio = poisson;
  if (name == "custom" && (youngs <= 0.0 || poisson == -2.0))
    throw dem::InputError(where + ": Boundary/plate material = custom needs Boundary/Young's modulus and Poisson's ratio");
  try {
    s.material.validate("Boundary/plate material");
  } catch (const std::invalid_argument& e) {
    throw dem::InputError(where + ": " + e.what());
  }
  parse_table(prm, boundary_table(), s, file);
  if (!(s.thickness > 0.0))
    throw dem::InputError(where + ": Boundary/thickness = " + std::to_string(s.thickness) +
                          " m is not allowed: the plate thickness must be > 0");
  if (!(s.divergence_fraction > 0.0))
    throw dem::InputError(where + ": Boundary/divergence fraction = " + std::to_string(s.divergence_fraction) +
                          " is not allowed: it must be > 0");
  s.top = plates != "bottom";
  s.bottom = plates != "top";
  from_prm_dir(s.mesh_file, prm_dir);
  return s;
}

// The points of one testing entry's text (Checkpoint/<entry>).
std::vector<TestingPoint> parse_points(const std::string& text, const char* entry, const std::string& prm_file) {
  std::vector<TestingPoint> v;
  std::istringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    const std::string all = item;
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    int phase = -1;
    const std::size_t plus = item.find('+');
    if (plus != std::string::npos) {
      const std::string ph = item.substr(0, plus);
      phase = ph == "pour" ? 0 : ph == "consolidation" ? 1 : ph == "shear" ? 2 : -2;
      item = item.substr(plus + 1);
    }
    char* end = nullptr;
    const double n = std::strtod(item.c_str(), &end);
    if (phase == -2 || end == item.c_str() || *end != '\0' || !(n >= 0.0) || n != std::floor(n))
      throw dem::InputError((prm_file.empty() ? std::string("defaults") : prm_file) + ": Checkpoint/" + entry +
                            ": item '" + all + "' is not a step N or pour+N, consolidation+N, shear+N (N >= 0)");
    v.emplace_back(phase, n);
  }
  return v;
}

}  // namespace

void declare_direct_shear_parameters(dealii::ParameterHandler& prm) {
  const DirectShearConfig d;
  declare_run_entries(prm, {{"particle", d.particle}, {"box", d.box}, {"plate", d.plate}});
  declare_table(prm, apparatus_table());
  declare_table(prm, boundary_table());
  declare_table(prm, run_table());
  declare_choices(prm);
}

RunInputs read_direct_shear_inputs(dealii::ParameterHandler& prm, const std::string& prm_file) {
  RunInputs r;
  if (!prm_file.empty()) dem::read_parameter_file(prm, prm_file);
  r.prm_file = prm_file;
  r.prm_dir = prm_file.find('/') == std::string::npos ? "" : prm_file.substr(0, prm_file.rfind('/') + 1);
  r.cfg = parse_apparatus(prm, r.prm_dir, prm_file);
  r.out.parse_parameters(prm);
  parse_table(prm, run_table(), r, prm_file);
  r.stop_points = parse_points(r.stop_text, "stop at step", prm_file);
  r.ckpt_points = parse_points(r.ckpt_text, "at steps", prm_file);
  r.kill_points = parse_points(r.kill_text, "kill at step", prm_file);
  if (r.lab_table.empty()) r.lab_table = dem::resource_path("data/lab_tables.csv");
  from_prm_dir(r.specimen, r.prm_dir);
  if (!r.specimen.empty() && !std::ifstream(r.specimen))
    throw dem::InputError("Checkpoint/specimen = '" + r.specimen + "': no such file");
  if (!r.specimen.empty() && !r.cfg.specimen_data.empty())
    throw dem::InputError(r.where() + ": Checkpoint/specimen and Specimen/data file are both set; allowed: one of them");
  r.boundary = parse_boundary(prm, r.prm_dir, prm_file);
  return r;
}

}  // namespace scenarios
