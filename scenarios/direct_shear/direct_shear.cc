// direct_shear: the laboratory direct shear test on rigid boundaries.
//   direct_shear [file.prm]             prepare a specimen and shear it
//   direct_shear file.prm --restart     continue from the output folder's last checkpoint
//   direct_shear file.prm --preview     write only the box and plate geometry (VTK)
//   direct_shear file.prm --mohr-coulomb  shear one prepared specimen at each stress of
//                                       Analysis/normal stresses and fit Mohr-Coulomb
//   direct_shear --print-parameters
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "analysis/lab_data.h"
#include "analysis/mohr_coulomb.h"
#include "analysis/shear_curve.h"
#include "lab/compliant_boundary.h"
#include "lab/direct_shear.h"
#include "dem/errors.h"
#include "io/number_format.h"
#include "io/parameters.h"
#include "io/resources.h"
#include "io/vtk_writer.h"
#include "scenarios/common/run_main.h"

namespace {

namespace P = dealii::Patterns;
volatile std::sig_atomic_t g_stop = 0;  // set by SIGINT / SIGTERM; polled by the run loop
void on_signal(int) { g_stop = 1; }

// A list entry of plain numbers (no unit suffixes), refused naming the file and the entry.
std::vector<double> parse_list(dealii::ParameterHandler& prm, const std::string& entry, const std::string& section,
                               const std::string& file, const std::string& unit, double lo, double hi) {
  return dem::parse_number_list(prm.get(entry), section + "/" + entry, file, unit, lo, hi);
}

void declare(dealii::ParameterHandler& prm) {
  const dem::DirectShearConfig d;
  dem::TimeParameters::declare_parameters(prm);
  dem::OutputParameters::declare_parameters(prm);
  dem::MaterialParameters::declare_parameters(prm, "particle", d.particle);
  dem::MaterialParameters::declare_parameters(prm, "box", d.box);
  dem::MaterialParameters::declare_parameters(prm, "plate", d.plate);
  prm.enter_subsection("Box");
  prm.declare_entry("diameter", "0.0635", P::Double(1e-4, 10), "Inner diameter D of the split box (m).");
  prm.declare_entry("specimen height", "0.03175", P::Double(1e-4, 10), "Specimen height H; the rings split at H/2 (m).");
  prm.declare_entry("ring gap", "0", P::Double(0, 1), "Opening between the two rings (m).");
  prm.declare_entry("cap clearance", "0.00025", P::Double(0, 0.01), "Radial clearance between cap plate and ring (m).");
  prm.declare_entry("ring lateral stiffness", "0", P::Double(),
                    "Lateral stiffness of the load cell and its mounting that hold the upper ring and the cap "
                    "along x while shearing (N/m, >= 0; 0: held rigidly). Under the shear force F the upper box "
                    "moves u = F / k along +x; critically damped (docs/user_guide.md).");
  prm.declare_entry("upper box mass", "1.0", P::Double(1e-6, 1e6),
                    "Mass of the upper ring and the frame parts moving with it (kg; the cap's mass is added); "
                    "used with ring lateral stiffness > 0.");
  prm.declare_entry("ring segments", std::to_string(d.plate_defaults.segments), P::Integer(8, 4096),
                    "Facets around the rings and the plate discs (sides of the inscribed polygon; the box area "
                    "is the polygon's). The sagitta R (1 - cos(pi / n)) is 9.6 um at 128 for R = 31.75 mm; "
                    "multiples of 4 keep the box symmetric about x and y.");
  prm.leave_subsection();
  prm.enter_subsection("Specimen");
  prm.declare_entry("data file", "", P::Anything(),
                    "A specimen prepared elsewhere (LIGGGHTS, LAMMPS, PFC exported): a LAMMPS data file, atom_style "
                    "sphere or granular (id type diameter density x y z, optional Velocities id vx vy vz wx wy wz; "
                    ".gz read as such; SI units), sheared instead of a specimen poured here (empty: poured). Every "
                    "sphere takes Materials/particle except its density; the Particles entries are then not used.");
  prm.declare_entry("offset", "0, 0, 0", P::Anything(),
                    "Added to the file's positions to place the spheres in the box frame: axis at x = y = 0, the "
                    "bottom plate's base face at z = 0 (m; three numbers).");
  prm.declare_entry("max overlap fraction", "0.05", P::Double(0, 1),
                    "Largest overlap accepted in the file, as a fraction of the radius (of the smaller sphere): "
                    "between spheres and between a sphere and the rings, the bottom plate or its glued balls.");
  prm.declare_entry("start", "consolidation", P::Selection("consolidation|settle"),
                    "consolidation: the cap comes down onto the file's spheres at once; settle: they first settle "
                    "under gravity, as at the end of a pour (Preparation/settle entries).");
  prm.declare_entry("write data", "none", P::Selection("none|consolidated|end|both"),
                    "Write the specimen as a LAMMPS data file into the output folder: specimen.data when "
                    "consolidated (beside specimen.ckpt), sheared.data at the end of the run, or both.");
  prm.leave_subsection();
  prm.enter_subsection("Plates");
  prm.declare_entry("top", "N", P::Anything(), "Top plate: N, R1.5, R4.8, T1.5, T4.8, S, F or STL.");
  prm.declare_entry("bottom", "N", P::Anything(), "Bottom plate: N, R1.5, R4.8, T1.5, T4.8, S, F or STL.");
  prm.declare_entry("rib width", "0.001", P::Double(1e-5, 0.1), "Rib width of R and T plates (m; assumed, see docs/geometry.md).");
  prm.declare_entry("rib height R", "0.001", P::Double(1e-5, 0.1), "Rib height of R plates (m; assumed).");
  prm.declare_entry("rib height T", "0.002", P::Double(1e-5, 0.1), "Rib height of T plates (m; assumed).");
  prm.declare_entry("sawtooth base", "0.003", P::Double(1e-5, 0.1), "Tooth base of S plates along x (m; Ch. 3: 3 mm).");
  prm.declare_entry("sawtooth height", "0.0015", P::Double(1e-5, 0.1), "Tooth height of S plates (m; Ch. 3: 1.5 mm).");
  prm.declare_entry("stl file", "", P::Anything(), "STL file of an STL plate (plate frame: axis at x = y = 0, base at z = 0).");
  prm.declare_entry("stl scale", "1", P::Double(1e-9, 1e9), "Factor from STL units to metres.");
  prm.leave_subsection();
  prm.enter_subsection("Particles");
  prm.declare_entry("number", "29298", P::Integer(1, 100000000), "Number of spheres (equal numbers of each diameter).");
  prm.declare_entry("diameters", "1.19e-3, 1.59e-3, 1.98e-3", P::List(P::Double(1e-7, 1), 1, 100, ","), "Sphere diameters (m).");
  prm.declare_entry("seed", "1", P::Integer(0), "Random seed of the cloud.");
  prm.declare_entry("cloud height factor", "5", P::Double(0.1, 100), "Height of the cloud cylinder over the box diameter (Ch. 4: 5).");
  prm.leave_subsection();
  prm.enter_subsection("Preparation");
  prm.declare_entry("normal stress", "50000", P::Double(1, 1e8), "Normal stress sigma_n of the servo-controlled cap (Pa).");
  prm.declare_entry("preparation friction", "-1", P::Double(-1, 10), "Inter-particle friction while pouring, restored when the cap comes down (-1: unchanged).");
  prm.declare_entry("settle time max", "1.0", P::Double(0, 1e3), "Longest pour before the cap is lowered anyway (s).");
  prm.declare_entry("settle kinetic energy", "1e-9", P::Double(0, 1), "Settled when the kinetic energy per particle is below this (J) and the highest particle rests on the bed.");
  prm.declare_entry("consolidation time", "0.02", P::Double(0, 1e3), "Time under the cap at sigma_n before shearing (s).");
  prm.declare_entry("target void ratio", "0", P::Double(0, 10),
                    "Shear only once the void ratio (from the box boundaries) is at most this; the "
                    "run stops with an error if consolidation ends above it (0: no target).");
  prm.declare_entry("spin time", "0", P::Double(0, 1e3),
                    "Layered spin densification (Kittu, Ch. 4): after the friction is restored, "
                    "the lower, middle and upper thirds are spun about x, y and z for this long (s; 0: off).");
  prm.declare_entry("spin rate", "0.01", P::Double(0, 1e6), "Angular velocity of the layered spin (rad/s).");
  prm.declare_entry("servo gain", "0.3", P::Double(1e-6, 0.999), "Fraction of the force error corrected per step (-).");
  prm.declare_entry("servo max speed", "0.05", P::Double(1e-9, 10), "Speed limit of the cap (m/s).");
  prm.leave_subsection();
  prm.enter_subsection("Shear");
  prm.declare_entry("velocity", "0.01", P::Double(), "Speed of the lower ring along +x (m/s; must be positive).");
  prm.declare_entry("displacement", "0.008", P::Double(), "Shear displacement at which the run stops (m).");
  prm.declare_entry("record interval", "5e-5", P::Double(1e-9, 1), "Shear displacement between CSV rows (m).");
  prm.declare_entry("frame interval", "5e-4", P::Double(1e-9, 1), "Shear displacement between VTK frames (m).");
  prm.declare_entry("profiles at", "0.001, 0.002, 0.004", P::Anything(), "Shear displacements for incremental displacement profiles (m).");
  prm.declare_entry("measurement radius", "0.012", P::Double(0, 1), "Radius of the five measurement spheres (m; 0: none).");
  prm.leave_subsection();
  prm.enter_subsection("Cap");
  prm.declare_entry("tilt", "fixed", P::Selection("fixed|free|spring"),
                    "Tilt of the top cap about x and y: fixed (rigid baseline), free, or a rotational spring.");
  prm.declare_entry("tilt stiffness", "0", P::Double(0, 1e12), "Rotational spring stiffness per axis (N m/rad; tilt = spring).");
  prm.declare_entry("tilt damping", "0", P::Double(0, 1e12), "Rotational damping per axis (N m s/rad; tilt = spring).");
  prm.declare_entry("mass", "0.5", P::Double(1e-6, 1e3), "Cap mass (kg); the tilt inertia is that of a disc of the cap's diameter.");
  prm.declare_entry("thickness", "0.01", P::Double(1e-4, 1), "Cap thickness for the tilt inertia (m).");
  prm.declare_entry("frame stiffness", "0", P::Double(),
                    "Vertical stiffness of the loading frame between the servo actuator and the cap while "
                    "shearing (N/m, >= 0; 0: the servo moves the cap directly). The servo holds the spring "
                    "force at the target; the cap (Cap/mass) moves under the particles and the spring, "
                    "critically damped (docs/user_guide.md).");
  prm.leave_subsection();
  prm.enter_subsection("Boundary");
  prm.declare_entry("model", "rigid", P::Selection("rigid|compliant"),
                    "rigid: the plates are rigid meshes (baseline); compliant: deal.II elastic plates "
                    "whose FE surface is the plate wall (docs/coupling.md).");
  prm.declare_entry("plates", "both", P::Selection("both|top|bottom"), "Which plates are compliant.");
  prm.declare_entry("plate material", "steel", P::Selection("rigid|steel|aluminium|gypsum|photopolymer|custom"),
                    "FE plate material: steel 200 GPa / 0.3, aluminium 70 GPa / 0.33, printed gypsum "
                    "2900 MPa / 0.27 / 1600 kg/m3, photopolymer 2000 MPa / 0.38, custom (give E and nu). "
                    "The particle-plate contact uses this E and nu too.");
  prm.declare_entry("Young's modulus", "0", P::Double(0, 1e15), "FE plate E (Pa); 0 takes the named material's.");
  prm.declare_entry("Poisson's ratio", "-2", P::Double(-10, 10), "FE plate nu, in (-1, 0.5); -2 takes the named material's.");
  prm.declare_entry("thickness", "0.005", P::Double(-1, 1), "Plate thickness below the particle face (m, > 0).");
  prm.declare_entry("cell size", "0", P::Double(0, 1), "Target FE cell size in the plate plane (m; 0: automatic).");
  prm.declare_entry("layers", "2", P::Integer(1, 64), "FE cells through the thickness.");
  prm.declare_entry("degree", "1", P::Integer(1, 2), "FE polynomial degree.");
  prm.declare_entry("coupling interval", "10", P::Integer(1, 100000),
                    "DEM steps per FE solve (sub-cycling ratio); checked against the stability limit.");
  prm.declare_entry("mesh file", "", P::Anything(), "Optional Gmsh .msh volume mesh of the plates (plate frame).");
  prm.declare_entry("divergence fraction", "0.5", P::Double(0, 100),
                    "Stop the run (keeping the last checkpoint) once a plate's FE displacement exceeds this "
                    "fraction of the thickness: a diverged coupled solution or a plate far too soft (> 0).");
  prm.leave_subsection();
  prm.enter_subsection("Checkpoint");
  prm.declare_entry("interval minutes", "10", P::Double(0, 1e6), "Wall-clock minutes between checkpoints (0: only at the end and on a signal).");
  prm.declare_entry("stop at step", "0", P::Anything(),
                    "Stop with a checkpoint once a listed point is reached, as on SIGTERM (for testing "
                    "restarts): a comma-separated list of steps N or points N steps into a phase, "
                    "pour+N, consolidation+N, shear+N; a run or a --restart stops at the first point "
                    "after the step it starts from (0 or empty: never).");
  prm.declare_entry("at steps", "", P::Anything(),
                    "Also write the checkpoint (and go on) at each listed point (as in stop at step).");
  prm.declare_entry("kill at step", "", P::Anything(),
                    "For testing restarts after a crash: the process kills itself with SIGKILL (no "
                    "checkpoint, no flush) at each listed point (as in stop at step) if it started "
                    "before the point of Checkpoint/at steps ahead of it in the same phase (so the "
                    "restart from that checkpoint goes on).");
  prm.declare_entry("specimen", "", P::Anything(), "A prepared specimen (specimen.ckpt of an earlier run with the same box, plates and particles) to shear instead of preparing one.");
  prm.leave_subsection();
  prm.enter_subsection("Analysis");
  prm.declare_entry("normal stresses", "50000, 100000, 150000", P::Anything(), "Normal stresses of --mohr-coulomb (Pa).");
  prm.declare_entry("lab table", "", P::Anything(), "Lab table CSV (default: data/lab_tables.csv of the source tree).");
  prm.leave_subsection();
}

// Specimen subsection: a specimen from a data file and the data files written. The Particles
// entries that shape the poured cloud are refused with a data file (they would be ignored).
void parse_specimen(dealii::ParameterHandler& prm, const std::string& prm_dir, const std::string& file,
                    dem::DirectShearConfig& c) {
  const std::string where = file.empty() ? std::string("defaults") : file;
  prm.enter_subsection("Specimen");
  c.specimen_data = prm.get("data file");
  if (!c.specimen_data.empty() && c.specimen_data.front() != '/') c.specimen_data = prm_dir + c.specimen_data;
  const std::vector<double> offset = parse_list(prm, "offset", "Specimen", file, "m", -1e4, 1e4);
  if (offset.size() != 3)
    throw dem::InputError(where + ": Specimen/offset = '" + prm.get("offset") + "' has " + std::to_string(offset.size()) +
                          " numbers; allowed: three (x, y, z in m)");
  c.specimen_offset = {offset[0], offset[1], offset[2]};
  c.specimen_max_overlap = prm.get_double("max overlap fraction");
  c.specimen_settle = prm.get("start") == "settle";
  const std::string write = prm.get("write data");
  c.write_data_consolidated = write == "consolidated" || write == "both";
  c.write_data_end = write == "end" || write == "both";
  prm.leave_subsection();
  const dem::DirectShearConfig d;
  if (c.specimen_data.empty()) return;
  for (const auto& [set, entry] : {std::pair{c.n_particles != d.n_particles, "number"},
                                   std::pair{c.diameters != d.diameters, "diameters"}, std::pair{c.seed != d.seed, "seed"},
                                   std::pair{c.cloud_height_factor != d.cloud_height_factor, "cloud height factor"}})
    if (set)
      throw dem::InputError(where + ": Particles/" + entry + " is set, but the spheres come from Specimen/data file = '" +
                            c.specimen_data + "': remove the entry (allowed: its default)");
}

dem::DirectShearConfig parse(dealii::ParameterHandler& prm, const std::string& prm_dir, const std::string& file) {
  dem::DirectShearConfig c;
  dem::TimeParameters time;
  time.parse_parameters(prm);
  c.time_step = time.time_step;
  c.safety_factor = time.safety_factor;
  c.rolling = time.rolling;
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
  prm.enter_subsection("Box");
  c.diameter = prm.get_double("diameter");
  c.height = prm.get_double("specimen height");
  c.ring_gap = prm.get_double("ring gap");
  c.cap_clearance = prm.get_double("cap clearance");
  c.ring_lateral_stiffness = prm.get_double("ring lateral stiffness");
  c.upper_box_mass = prm.get_double("upper box mass");
  c.plate_defaults.segments = static_cast<int>(prm.get_integer("ring segments"));
  prm.leave_subsection();
  prm.enter_subsection("Plates");
  c.top_plate = prm.get("top");
  c.bottom_plate = prm.get("bottom");
  c.plate_defaults.rib_width = prm.get_double("rib width");
  c.plate_defaults.rib_height_r = prm.get_double("rib height R");
  c.plate_defaults.rib_height_t = prm.get_double("rib height T");
  c.plate_defaults.sawtooth_base = prm.get_double("sawtooth base");
  c.plate_defaults.sawtooth_height = prm.get_double("sawtooth height");
  c.plate_defaults.stl_path = prm.get("stl file");
  if (!c.plate_defaults.stl_path.empty() && c.plate_defaults.stl_path.front() != '/')
    c.plate_defaults.stl_path = prm_dir + c.plate_defaults.stl_path;
  c.plate_defaults.stl_scale = prm.get_double("stl scale");
  prm.leave_subsection();
  prm.enter_subsection("Particles");
  c.n_particles = prm.get_integer("number");
  c.diameters = parse_list(prm, "diameters", "Particles", file, "m", 1e-7, 1);
  c.seed = prm.get_integer("seed");
  c.cloud_height_factor = prm.get_double("cloud height factor");
  prm.leave_subsection();
  prm.enter_subsection("Preparation");
  c.normal_stress = prm.get_double("normal stress");
  c.preparation_friction = prm.get_double("preparation friction");
  c.settle_time_max = prm.get_double("settle time max");
  c.settle_kinetic_energy = prm.get_double("settle kinetic energy");
  c.consolidation_time = prm.get_double("consolidation time");
  c.target_void_ratio = prm.get_double("target void ratio");
  c.spin_time = prm.get_double("spin time");
  c.spin_rate = prm.get_double("spin rate");
  c.servo_gain = prm.get_double("servo gain");
  c.servo_max_speed = prm.get_double("servo max speed");
  prm.leave_subsection();
  prm.enter_subsection("Shear");
  c.shear_velocity = prm.get_double("velocity");
  c.shear_displacement = prm.get_double("displacement");
  c.record_interval = prm.get_double("record interval");
  c.frame_interval = prm.get_double("frame interval");
  c.profile_at = parse_list(prm, "profiles at", "Shear", file, "m", 0, 10);
  c.measurement_radius = prm.get_double("measurement radius");
  prm.leave_subsection();
  prm.enter_subsection("Cap");
  c.cap_tilt = prm.get("tilt");
  c.cap_tilt_stiffness = prm.get_double("tilt stiffness");
  c.cap_tilt_damping = prm.get_double("tilt damping");
  c.cap_mass = prm.get_double("mass");
  c.cap_thickness = prm.get_double("thickness");
  c.frame_stiffness = prm.get_double("frame stiffness");
  prm.leave_subsection();
  parse_specimen(prm, prm_dir, file, c);
  return c;
}

// Boundary subsection: empty when the model is rigid.
std::optional<coupling::CompliantSettings> parse_boundary(dealii::ParameterHandler& prm, const std::string& prm_dir,
                                                          const std::string& file) {
  prm.enter_subsection("Boundary");
  struct Leave {
    dealii::ParameterHandler& p;
    ~Leave() { p.leave_subsection(); }
  } leave{prm};
  if (prm.get("model") == "rigid") return std::nullopt;
  coupling::CompliantSettings s;
  const std::string where = file.empty() ? std::string("defaults") : file;
  const std::string name = prm.get("plate material");
  if (name == "custom") {
    s.material = fem::ElasticMaterial::named("steel");
    s.material.name = "custom";
  } else {
    s.material = fem::ElasticMaterial::named(name);
  }
  if (prm.get_double("Young's modulus") > 0.0) s.material.youngs_modulus = prm.get_double("Young's modulus");
  if (prm.get_double("Poisson's ratio") != -2.0) s.material.poisson_ratio = prm.get_double("Poisson's ratio");
  if (name == "custom" && (prm.get_double("Young's modulus") <= 0.0 || prm.get_double("Poisson's ratio") == -2.0))
    throw dem::InputError(where + ": Boundary/plate material = custom needs Boundary/Young's modulus and Poisson's ratio");
  try {
    s.material.validate("Boundary/plate material");
  } catch (const std::invalid_argument& e) {
    throw dem::InputError(where + ": " + e.what());
  }
  s.thickness = prm.get_double("thickness");
  if (!(s.thickness > 0.0))
    throw dem::InputError(where + ": Boundary/thickness = " + std::to_string(s.thickness) +
                          " m is not allowed: the plate thickness must be > 0");
  s.cell_size = prm.get_double("cell size");
  s.layers = prm.get_integer("layers");
  s.degree = prm.get_integer("degree");
  s.interval = prm.get_integer("coupling interval");
  s.divergence_fraction = prm.get_double("divergence fraction");
  if (!(s.divergence_fraction > 0.0))
    throw dem::InputError(where + ": Boundary/divergence fraction = " + std::to_string(s.divergence_fraction) +
                          " is not allowed: it must be > 0");
  const std::string plates = prm.get("plates");
  s.top = plates != "bottom";
  s.bottom = plates != "top";
  s.mesh_file = prm.get("mesh file");
  if (!s.mesh_file.empty() && s.mesh_file.front() != '/') s.mesh_file = prm_dir + s.mesh_file;
  return s;
}

// The lab tables shipped with the project (installed or in the source tree).
std::string source_data_table() { return dem::resource_path("data/lab_tables.csv"); }

// Peak, residual and the matching lab row of one shear record. A record too short for the
// curve features is an error where the peak is needed (`required`), otherwise only reported
// (the run itself is complete; the return value is then NaN).
double report_curve(const std::string& csv, const dem::DirectShearConfig& c, const std::string& lab_table,
                    std::ostream& log, bool required = true) {
  const analysis::ShearCurve curve = analysis::read_shear_curve_csv(csv);
  const double window = std::min(1.0, 0.25 * curve.displacement_mm.back());
  analysis::CurveFeatures f;
  try {
    f = analysis::curve_features(curve, window, std::min(0.2, 0.1 * curve.displacement_mm.back()));
  } catch (const analysis::InputError& e) {
    if (required) throw;
    log << "analysis: skipped (" << e.what() << ")\n";
    return std::numeric_limits<double>::quiet_NaN();
  }
  log << "analysis: peak " << f.peak_kPa << " kPa at " << f.displacement_at_peak_mm << " mm, residual "
      << f.residual_kPa << " kPa (last " << window << " mm), largest contraction " << f.max_contraction_mm << " mm\n";
  if (std::ifstream(lab_table)) {
    const auto rows = analysis::read_lab_table(lab_table);
    const std::string boundary = c.top_plate == c.bottom_plate ? c.top_plate : c.bottom_plate;
    if (const analysis::LabRow* row = analysis::find_lab_row(rows, boundary, c.normal_stress * 1e-3, "D"))
      log << "analysis: " << analysis::compare_with_lab(*row, f.peak_kPa) << "\n";
    else
      log << "analysis: no lab row for boundary " << boundary << " at " << c.normal_stress * 1e-3 << " kPa\n";
  }
  return f.peak_kPa;
}

// Testing points of Checkpoint/stop at step, at steps, kill at step: "N" (step N) or
// "pour+N", "consolidation+N", "shear+N" (N steps into the phase; phase -1: absolute step).
using TestingPoint = std::pair<int, double>;
std::vector<TestingPoint> parse_points(dealii::ParameterHandler& prm, const char* entry, const std::string& prm_file) {
  std::vector<TestingPoint> v;
  std::istringstream in(prm.get(entry));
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

// Everything a run reads from its parameter file besides the apparatus.
struct RunInputs {
  dem::DirectShearConfig cfg;
  dem::OutputParameters out;
  double ckpt_minutes = 0.0;
  std::vector<TestingPoint> stop_points, ckpt_points, kill_points;
  std::string specimen, lab_table, prm_file, prm_dir;
  std::vector<double> stresses;
  std::optional<coupling::CompliantSettings> boundary;
  std::string where() const { return prm_file.empty() ? std::string("defaults") : prm_file; }
};

RunInputs read_inputs(dealii::ParameterHandler& prm, const std::string& prm_file) {
  RunInputs r;
  if (!prm_file.empty()) dem::read_parameter_file(prm, prm_file);
  r.prm_file = prm_file;
  r.prm_dir = prm_file.find('/') == std::string::npos ? "" : prm_file.substr(0, prm_file.rfind('/') + 1);
  r.cfg = parse(prm, r.prm_dir, prm_file);
  r.out.parse_parameters(prm);
  prm.enter_subsection("Checkpoint");
  r.ckpt_minutes = prm.get_double("interval minutes");
  r.stop_points = parse_points(prm, "stop at step", prm_file);
  r.ckpt_points = parse_points(prm, "at steps", prm_file);
  r.kill_points = parse_points(prm, "kill at step", prm_file);
  r.specimen = prm.get("specimen");
  prm.leave_subsection();
  prm.enter_subsection("Analysis");
  r.stresses = parse_list(prm, "normal stresses", "Analysis", prm_file, "Pa", 1, 1e9);
  r.lab_table = prm.get("lab table");
  prm.leave_subsection();
  if (r.lab_table.empty()) r.lab_table = source_data_table();
  if (!r.specimen.empty() && r.specimen.front() != '/') r.specimen = r.prm_dir + r.specimen;
  if (!r.specimen.empty() && !std::ifstream(r.specimen))
    throw dem::InputError("Checkpoint/specimen = '" + r.specimen + "': no such file");
  if (!r.specimen.empty() && !r.cfg.specimen_data.empty())
    throw dem::InputError(r.where() + ": Checkpoint/specimen and Specimen/data file are both set; allowed: one of them");
  r.boundary = parse_boundary(prm, r.prm_dir, prm_file);
  return r;
}

// The apparatus of a run: the FE plates first (their surfaces become the plate walls and the
// particle-plate contact takes the FE material's E and nu), then the box and specimen, all
// checked before any output is written; errors name the file.
struct Apparatus {
  std::unique_ptr<coupling::CompliantBoundary> compliant;
  std::unique_ptr<dem::DirectShear> test;
};

Apparatus build_apparatus(const RunInputs& in) {
  Apparatus a;
  dem::DirectShearConfig cfg = in.cfg;
  const auto& bs = in.boundary;
  if (bs) {
    if (!bs->material.rigid()) {
      cfg.plate.youngs_modulus = bs->material.youngs_modulus;
      cfg.plate.poisson_ratio = bs->material.poisson_ratio;
    }
    try {
      a.compliant = std::make_unique<coupling::CompliantBoundary>(*bs, cfg);
    } catch (const std::runtime_error& e) {  // std::invalid_argument or a deal.II / Gmsh failure
      throw dem::InputError(in.where() + ": " + e.what());
    } catch (const std::invalid_argument& e) {
      throw dem::InputError(in.where() + ": " + e.what());
    }
    a.compliant->configure(cfg);
  }
  try {
    a.test = std::make_unique<dem::DirectShear>(cfg);
    if (a.compliant) a.compliant->attach(*a.test);
  } catch (const dem::InputError& e) {
    throw dem::InputError(in.where() + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw dem::InputError(in.where() + ": " + e.what());
  }
  if (a.compliant) {
    const auto& st = a.compliant->stability();
    if (bs->material.rigid())
      std::cout << "direct_shear: rigid plates on the FE surface mesh (Boundary/plate material = rigid: "
                   "nothing is solved)\n" << a.compliant->describe() << std::endl;
    else
      std::cout << "direct_shear: compliant plates (" << a.compliant->n_plates() << "), coupling every "
                << bs->interval << " steps (limit " << st.max_interval << "); contact / surface stiffness g = "
                << st.ratio << "\n" << a.compliant->describe() << std::endl;
  }
  const dem::DirectShear& t = *a.test;
  const dem::DirectShearConfig& c = in.cfg;
  std::cout << "direct_shear: " << t.n_mobile() << " spheres, box " << c.diameter * 1e3 << " x "
            << c.height * 1e3 << " mm, plates " << c.top_plate << " / " << c.bottom_plate
            << ", dt = " << t.simulation().dt() << " s, sigma_n = " << c.normal_stress * 1e-3
            << " kPa, shear " << c.shear_velocity << " m/s (I = " << t.inertial_number() << ")" << std::endl;
  return a;
}

// When a run stops or writes a checkpoint: SIGINT / SIGTERM, and the testing points.
class RunControl {
 public:
  explicit RunControl(const RunInputs& in) : in_(in), ckpt_done_(in.ckpt_points.size(), false) {}
  // Starts watching a run of `test` from its present step.
  void watch(dem::DirectShear& test) {
    test_ = &test;
    start_step_ = static_cast<double>(test.simulation().step_count());
  }
  bool stop() const {
    if (test_) {
      for (const auto& k : in_.kill_points) {
        // The checkpoint point ahead of the kill, in the same phase.
        TestingPoint ahead{k.first, -1.0};
        for (const auto& c : in_.ckpt_points)
          if (c.first == k.first && c.second < k.second) ahead.second = std::max(ahead.second, c.second);
        if (ahead.second >= 0.0 && reached(k) && start_step_ < step_of(ahead)) std::raise(SIGKILL);
      }
      for (const auto& p : in_.stop_points)
        if (reached(p)) return true;
    }
    return g_stop != 0;
  }
  bool checkpoint_now() {
    bool now = false;
    for (std::size_t k = 0; k < in_.ckpt_points.size(); ++k)
      if (!ckpt_done_[k] && reached(in_.ckpt_points[k])) now = ckpt_done_[k] = true;
    return now;
  }

 private:
  // The step of a testing point: +inf before its phase, -1 after it.
  double step_of(const TestingPoint& p) const {
    if (p.first < 0) return p.second;
    const int phase = test_->state().phase;
    if (phase < p.first) return std::numeric_limits<double>::infinity();
    if (phase > p.first) return -1.0;
    return std::round(test_->state().phase_start_time / test_->simulation().dt()) + p.second;
  }
  // Reached in this run: after the step it started from, at or before the present step.
  bool reached(const TestingPoint& p) const {
    const double s = step_of(p);
    return s > start_step_ && static_cast<double>(test_->simulation().step_count()) >= s && s > 0.0;
  }
  const RunInputs& in_;
  dem::DirectShear* test_ = nullptr;
  double start_step_ = 0.0;
  std::vector<bool> ckpt_done_;
};

// --mohr-coulomb: prepare once (or take the given specimen), shear it at each normal stress
// and fit the Mohr-Coulomb line through the peaks.
int run_mohr_coulomb(const RunInputs& in, RunControl& control) {
  const auto stop = [&] { return control.stop(); };
  std::string spec = in.specimen;
  if (spec.empty()) {
    dem::DirectShearConfig prep = in.cfg;
    prep.shear_displacement = prep.record_interval;  // stop right after consolidation
    dem::DirectShear first(prep);
    if (!first.run(in.out.folder, in.out, in.ckpt_minutes, stop, std::cout, false)) return dem::kExitInterrupted;
    spec = in.out.folder + "/specimen.ckpt";
  }
  std::vector<double> sig, tau;
  for (double s : in.stresses) {
    const std::string sub = in.out.folder + "/sigma_" + std::to_string(static_cast<long>(s / 1000)) + "kPa";
    dem::prepare_output_folder(sub, in.out.overwrite);
    dem::DirectShearConfig c = in.cfg;
    c.normal_stress = s;
    dem::DirectShear t(c);
    t.load_specimen(spec);
    std::cout << "direct_shear: shearing the specimen at " << s * 1e-3 << " kPa into " << sub << std::endl;
    if (!t.run(sub, in.out, in.ckpt_minutes, stop, std::cout, false)) return dem::kExitInterrupted;
    sig.push_back(s * 1e-3);
    tau.push_back(report_curve(sub + "/shear.csv", c, in.lab_table, std::cout));
  }
  const analysis::MohrCoulombFit fit = analysis::fit_mohr_coulomb(sig, tau);
  std::cout << "analysis: Mohr-Coulomb over " << fit.n << " normal stresses: phi' = " << fit.phi_deg
            << " deg, intercept " << fit.cohesion_kPa << " kPa (r^2 = " << fit.r_squared << ")" << std::endl;
  std::ofstream(in.out.folder + "/mohr_coulomb.txt") << "phi_deg " << fit.phi_deg << "\nintercept_kPa "
                                                      << fit.cohesion_kPa << "\nr_squared " << fit.r_squared << "\n";
  return dem::kExitSuccess;
}

// The FE solves' share of the run's wall time.
void report_compliant(const coupling::CompliantBoundary& c, double wall) {
  std::cout << "direct_shear: compliant plates: " << c.n_solves() << " FE solves (" << c.n_refined()
            << " with iterative refinement), " << c.solve_seconds() << " s of " << wall << " s wall time ("
            << 100.0 * c.solve_seconds() / std::max(wall, 1e-9) << " %)" << std::endl;
}

constexpr const char* kUsage =
    "direct_shear [file.prm] [--restart | --preview | --mohr-coulomb] | --print-parameters";

}  // namespace

int main(int argc, char** argv) {
  dealii::ParameterHandler prm;
  declare(prm);
  const auto cl = scenarios::parse_command_line(argc, argv, "direct_shear", kUsage,
                                                {"--restart", "--preview", "--mohr-coulomb"}, prm);
  if (cl.exit_now) return *cl.exit_now;
  const bool restart = cl.has("--restart"), preview = cl.has("--preview"), mohr = cl.has("--mohr-coulomb");
  if (restart && (mohr || preview)) {
    std::cerr << "direct_shear: error: --restart continues the run in Output/folder from its checkpoint and cannot be "
                 "combined with " << (mohr ? "--mohr-coulomb" : "--preview") << ", which starts over\n";
    return dem::kExitBadInput;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  return scenarios::run_main("direct_shear", [&]() -> int {
    const RunInputs in = read_inputs(prm, cl.prm_file);
    const std::string ckpt = in.out.folder + "/checkpoint.ckpt";
    if (restart && !std::ifstream(ckpt))
      throw dem::InputError("--restart: no checkpoint '" + ckpt + "' (Output/folder = '" + in.out.folder + "')");
    if (in.boundary && mohr)
      throw dem::InputError("--mohr-coulomb shears with the rigid boundary model only (Boundary/model = rigid)");
    Apparatus a = build_apparatus(in);
    dem::DirectShear& test = *a.test;
    if (preview) {
      dem::prepare_output_folder(in.out.folder, in.out.overwrite);
      dem::write_mesh_vtp(in.out.folder + "/geometry.vtp", test.preview_geometry(), {});
      std::cout << "direct_shear: geometry written to " << in.out.folder << "/geometry.vtp" << std::endl;
      return dem::kExitSuccess;
    }
    if (!restart) {
      dem::prepare_output_folder(in.out.folder, in.out.overwrite);
      dem::write_resolved_parameters(prm, in.out.folder + "/parameters.prm");
    }
    RunControl control(in);
    if (mohr) return run_mohr_coulomb(in, control);
    if (restart) {
      test.load_checkpoint(ckpt);
      std::cout << "direct_shear: restarting from " << ckpt << " at t = " << test.simulation().time() << " s" << std::endl;
    } else if (!in.specimen.empty()) {
      test.load_specimen(in.specimen);
      std::cout << "direct_shear: shearing the prepared specimen " << in.specimen << std::endl;
    }
    control.watch(test);
    test.set_checkpoint_hook([&] { return control.checkpoint_now(); });
    const auto wall_start = std::chrono::steady_clock::now();
    const bool finished =
        test.run(in.out.folder, in.out, in.ckpt_minutes, [&] { return control.stop(); }, std::cout, restart);
    if (a.compliant && !in.boundary->material.rigid())
      report_compliant(*a.compliant, std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count());
    if (!finished) return dem::kExitInterrupted;
    report_curve(in.out.folder + "/shear.csv", in.cfg, in.lab_table, std::cout, false);
    std::cout << "direct_shear: done; " << in.out.folder << "/shear.csv, " << in.out.folder << "/scene.pvd" << std::endl;
    return dem::kExitSuccess;
  });
}
