// settle: pours a random cloud of spheres into a cylinder and lets it settle under gravity.
//   settle [file.prm]          run (built-in defaults without a file)
//   settle --print-parameters  print the full parameter reference
#include <algorithm>
#include <iostream>
#include <memory>
#include <sstream>

#include "dem/errors.h"
#include "dem/mpi_domain.h"
#include "dem/time_step.h"
#include "dem/triangle_mesh.h"
#include "io/output.h"
#include "io/parameters.h"
#include "io/stl.h"
#include "lab/pour.h"
#include "scenarios/common/parameter_table.h"
#include "scenarios/common/run_main.h"

namespace {

using namespace scenarios::parameter_table;

// What a run reads from its parameter file besides Time, Output and the materials; the
// defaults here are the entries' defaults.
struct Settings {
  std::size_t number = 3000;
  std::vector<double> diameters{1.19e-3, 1.59e-3, 1.98e-3};
  std::size_t seed = 1;
  double radius = 0.03175;        // m
  double cloud_bottom = 0.005;    // m
  double solid_fraction = 0.2;
  std::string floor_mesh;
  double floor_scale = 1.0;
  dem::Material grain{"particle", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};
  dem::Material wall{"wall", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};
};

const std::vector<Entry<Settings>>& table() {
  using S = Settings;
  static const std::vector<Entry<S>> t = {
      {"Particles", "number", member(&S::number), integer(1, 100000000),
       "Number of spheres, equal numbers of each diameter."},
      {"Particles", "diameters", member(&S::diameters), list_of(1e-7, 10.0), "Sphere diameters (m).", "m", 1e-7, 10.0},
      {"Particles", "seed", member(&S::seed), integer(0), "Random seed of the cloud."},
      {"Container", "radius", member(&S::radius), real(1e-6, 100.0), "Inner radius of the cylinder (m)."},
      {"Container", "cloud bottom", member(&S::cloud_bottom), real(0.0, 100.0),
       "Height of the bottom of the initial cloud above the floor (m)."},
      {"Container", "cloud solid fraction", member(&S::solid_fraction), real(0.01, 0.5),
       "Solid fraction of the initial cloud; sets its height (-)."},
      {"Container", "floor mesh", member(&S::floor_mesh), text(),
       "Optional STL file (ASCII or binary) used as the floor instead of the "
       "plane z = 0; a relative path is taken from the .prm file's folder."},
      {"Container", "floor mesh scale", member(&S::floor_scale), real(1e-9, 1e9),
       "Factor from STL units to metres (1e-3 for files in mm)."},
  };
  return t;
}

void declare(dealii::ParameterHandler& prm) {
  const Settings d;
  declare_run_entries(prm, {{"particle", d.grain}, {"wall", d.wall}});
  declare_table(prm, table());
}

// A run as the parameter file says: its settings, and the simulation built from them.
struct Run {
  dem::TimeParameters time;
  dem::OutputParameters output;
  Settings settings;
  dem::CloudSpec cloud;
  double rayleigh_dt = 0.0;
  std::unique_ptr<dem::Simulation> sim;
};

Run read_run(dealii::ParameterHandler& prm, const std::string& prm_file) {
  Run r;
  if (!prm_file.empty()) dem::read_parameter_file(prm, prm_file);
  r.time.parse_parameters(prm);
  r.output.parse_parameters(prm);
  Settings& s = r.settings;
  s.grain = dem::MaterialParameters::parse_parameters(prm, "particle");
  s.wall = dem::MaterialParameters::parse_parameters(prm, "wall");
  parse_table(prm, table(), s, prm_file);
  const auto slash = prm_file.find_last_of('/');
  if (!s.floor_mesh.empty() && s.floor_mesh.front() != '/' && slash != std::string::npos)
    s.floor_mesh = prm_file.substr(0, slash + 1) + s.floor_mesh;
  return r;
}

// The cloud, the simulation and its walls; the STL floor is read before anything is
// written, so that a bad file stops the run at once.
void build(Run& r, const std::shared_ptr<dem::Domain>& domain) {
  const Settings& s = r.settings;
  std::unique_ptr<dem::TriangleMesh> floor;
  if (!s.floor_mesh.empty()) floor = std::make_unique<dem::TriangleMesh>(dem::read_stl(s.floor_mesh, s.floor_scale));
  dem::MaterialTable materials;
  const int m_grain = materials.add(s.grain);
  const int m_wall = materials.add(s.wall);
  dem::CloudSpec& cloud = r.cloud;
  cloud.count = s.number;
  for (double d : s.diameters) cloud.radii.push_back(0.5 * d);
  cloud.seed = s.seed;
  cloud.cylinder_radius = s.radius;
  cloud.z_min = s.cloud_bottom;
  cloud.density = s.grain.density;
  cloud.material = m_grain;
  cloud.gap = 0.05 * *std::min_element(cloud.radii.begin(), cloud.radii.end());
  cloud.z_max = cloud.z_min + dem::cloud_height_for(cloud, s.solid_fraction);
  dem::ParticleData particles = dem::random_cloud_in_cylinder(cloud);
  dem::SimulationSettings settings;
  r.rayleigh_dt = dem::rayleigh_time_step(particles, materials);
  settings.dt = dem::choose_time_step(r.time.time_step, r.time.safety_factor, r.rayleigh_dt, "Time/time step");
  settings.gravity = r.time.gravity;
  settings.skin = r.time.skin;
  settings.sort_interval = r.time.sort_interval;
  settings.contact = r.time.contact;
  r.sim = std::make_unique<dem::Simulation>(std::move(particles), std::move(materials), settings, domain);
  if (floor)
    r.sim->add_wall(std::make_unique<dem::MeshWall>("floor", m_wall, std::move(*floor)));
  else
    r.sim->add_wall(std::make_unique<dem::PlaneWall>("floor", m_wall, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
  r.sim->add_wall(std::make_unique<dem::CylinderWall>("cylinder", m_wall, 0.0, 0.0, cloud.cylinder_radius));
}

// Runs to Time/end time with output and progress, and reports the floor's load.
void settle(Run& r, std::ostream& log) {
  dem::Simulation& sim = *r.sim;
  const dem::Domain& domain = sim.domain();
  log << "settle: " << sim.n_particles_global() << " spheres"
      << (domain.distributed() ? " on " + std::to_string(domain.size()) + " ranks" : std::string())
      << ", cloud height " << r.cloud.z_max - r.cloud.z_min << " m, dt = " << sim.dt() << " s (Rayleigh "
      << r.rayleigh_dt << " s), " << std::llround(r.time.end_time / sim.dt()) << " steps, output in "
      << r.output.folder << std::endl;
  dem::DemOutput out(r.output.folder, r.output);
  dem::ProgressReporter progress(log, r.output.progress_interval, r.time.end_time);
  dem::run_until(sim, r.time.end_time, &out, &progress);
  progress.finish(sim.time(), sim.step_count());
  const dem::Vec3 f = sim.wall(0).force();  // a sum over the ranks
  const double weight = sim.total_mass() * -r.time.gravity.z, energy = sim.kinetic_energy();
  log << "floor force " << -f.z << " N against weight " << weight << " N; kinetic energy " << energy << " J; "
      << out.n_frames() << " frames in " << r.output.folder << "/scene.pvd" << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  dem::MpiSession mpi(argc, argv);  // under mpirun: the spheres are shared among the ranks
  dealii::ParameterHandler prm;
  declare(prm);
  const scenarios::CommandLine cl =
      scenarios::parse_command_line(argc, argv, "settle", "settle [file.prm] | --print-parameters", {}, prm);
  if (cl.exit_now) return *cl.exit_now;
  return scenarios::run_main("settle", [&]() -> int {
    Run r = read_run(prm, cl.prm_file);
    const std::shared_ptr<dem::Domain> domain = dem::make_domain();
    build(r, domain);
    // Everything is checked: only now is the output folder touched (by rank 0, before any
    // other rank writes).
    const bool root = domain->rank() == 0;
    if (root) {
      dem::prepare_output_folder(r.output.folder, r.output.overwrite);
      dem::write_resolved_parameters(prm, r.output.folder + "/parameters.prm");
    }
    domain->max(0.0);
    std::ostringstream quiet;
    settle(r, root ? std::cout : quiet);
    return dem::kExitSuccess;
  });
}
