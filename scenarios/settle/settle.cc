// settle: pours a random cloud of spheres into a cylinder and lets it settle under gravity.
//   settle [file.prm]          run (built-in defaults without a file)
//   settle --print-parameters  print the full parameter reference
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include <iostream>
#include <sstream>

#include "dem/errors.h"
#include "dem/mpi_domain.h"
#include "io/output.h"
#include "io/parameters.h"
#include "lab/pour.h"
#include "scenarios/common/run_main.h"
#include "dem/time_step.h"
#include "dem/triangle_mesh.h"
#include "io/stl.h"

namespace {

void declare(dealii::ParameterHandler& prm) {
  dem::TimeParameters::declare_parameters(prm);
  dem::OutputParameters::declare_parameters(prm);
  dem::Material grain{"particle", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};
  dem::Material wall{"wall", 54.6e9, 0.3, 7780, 0.6, 0.0963, 0.0};
  dem::MaterialParameters::declare_parameters(prm, "particle", grain);
  dem::MaterialParameters::declare_parameters(prm, "wall", wall);
  prm.enter_subsection("Particles");
  prm.declare_entry("number", "3000", dealii::Patterns::Integer(1, 100000000),
                    "Number of spheres, equal numbers of each diameter.");
  prm.declare_entry("diameters", "1.19e-3, 1.59e-3, 1.98e-3",
                    dealii::Patterns::List(dealii::Patterns::Double(1e-7, 10.0), 1, 100, ","),
                    "Sphere diameters (m).");
  prm.declare_entry("seed", "1", dealii::Patterns::Integer(0), "Random seed of the cloud.");
  prm.leave_subsection();
  prm.enter_subsection("Container");
  prm.declare_entry("radius", "0.03175", dealii::Patterns::Double(1e-6, 100.0),
                    "Inner radius of the cylinder (m).");
  prm.declare_entry("cloud bottom", "0.005", dealii::Patterns::Double(0.0, 100.0),
                    "Height of the bottom of the initial cloud above the floor (m).");
  prm.declare_entry("cloud solid fraction", "0.2", dealii::Patterns::Double(0.01, 0.5),
                    "Solid fraction of the initial cloud; sets its height (-).");
  prm.declare_entry("floor mesh", "", dealii::Patterns::Anything(),
                    "Optional STL file (ASCII or binary) used as the floor instead of the "
                    "plane z = 0; a relative path is taken from the .prm file's folder.");
  prm.declare_entry("floor mesh scale", "1", dealii::Patterns::Double(1e-9, 1e9),
                    "Factor from STL units to metres (1e-3 for files in mm).");
  prm.leave_subsection();
}

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) v.push_back(std::stod(item));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  dem::MpiSession mpi(argc, argv);  // under mpirun: the spheres are shared among the ranks
  dealii::ParameterHandler prm;
  declare(prm);
  const scenarios::CommandLine cl =
      scenarios::parse_command_line(argc, argv, "settle", "settle [file.prm] | --print-parameters", {}, prm);
  if (cl.exit_now) return *cl.exit_now;
  const std::string& prm_file = cl.prm_file;
  return scenarios::run_main("settle", [&]() -> int {
    if (!prm_file.empty()) dem::read_parameter_file(prm, prm_file);
    dem::TimeParameters time;
    time.parse_parameters(prm);
    dem::OutputParameters output;
    output.parse_parameters(prm);
    dem::MaterialTable materials;
    const dem::Material grain = dem::MaterialParameters::parse_parameters(prm, "particle");
    const int m_grain = materials.add(grain);
    const int m_wall = materials.add(dem::MaterialParameters::parse_parameters(prm, "wall"));

    dem::CloudSpec cloud;
    prm.enter_subsection("Particles");
    cloud.count = prm.get_integer("number");
    for (double d : parse_list(prm.get("diameters"))) cloud.radii.push_back(0.5 * d);
    cloud.seed = prm.get_integer("seed");
    prm.leave_subsection();
    prm.enter_subsection("Container");
    cloud.cylinder_radius = prm.get_double("radius");
    cloud.z_min = prm.get_double("cloud bottom");
    const double fraction = prm.get_double("cloud solid fraction");
    std::string floor_mesh = prm.get("floor mesh");
    const double floor_scale = prm.get_double("floor mesh scale");
    prm.leave_subsection();
    // Read the STL before anything is written, so that a bad file stops the run at once.
    std::unique_ptr<dem::TriangleMesh> floor;
    if (!floor_mesh.empty()) {
      if (floor_mesh.front() != '/' && !prm_file.empty()) {
        const auto slash = prm_file.find_last_of('/');
        if (slash != std::string::npos) floor_mesh = prm_file.substr(0, slash + 1) + floor_mesh;
      }
      floor = std::make_unique<dem::TriangleMesh>(dem::read_stl(floor_mesh, floor_scale));
    }
    cloud.density = grain.density;
    cloud.material = m_grain;
    cloud.gap = 0.05 * *std::min_element(cloud.radii.begin(), cloud.radii.end());
    cloud.z_max = cloud.z_min + dem::cloud_height_for(cloud, fraction);

    dem::ParticleData particles = dem::random_cloud_in_cylinder(cloud);
    dem::SimulationSettings settings;
    const double dt_r = dem::rayleigh_time_step(particles, materials);
    settings.dt = dem::choose_time_step(time.time_step, time.safety_factor, dt_r, "Time/time step");
    // Everything is checked: only now is the output folder touched (by rank 0, before any
    // other rank writes).
    const std::shared_ptr<dem::Domain> domain = dem::make_domain();
    const bool root = domain->rank() == 0;
    if (root) {
      dem::prepare_output_folder(output.folder, output.overwrite);
      dem::write_resolved_parameters(prm, output.folder + "/parameters.prm");
    }
    domain->max(0.0);
    std::ostringstream quiet;
    std::ostream& log = root ? std::cout : quiet;
    settings.gravity = time.gravity;
    settings.skin = time.skin;
    settings.sort_interval = time.sort_interval;
    settings.contact.rolling = time.rolling;
    dem::Simulation sim(std::move(particles), std::move(materials), settings, domain);
    if (floor)
      sim.add_wall(std::make_unique<dem::MeshWall>("floor", m_wall, std::move(*floor)));
    else
      sim.add_wall(std::make_unique<dem::PlaneWall>("floor", m_wall, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
    sim.add_wall(std::make_unique<dem::CylinderWall>("cylinder", m_wall, 0.0, 0.0, cloud.cylinder_radius));

    log << "settle: " << sim.n_particles_global() << " spheres"
        << (domain->distributed() ? " on " + std::to_string(domain->size()) + " ranks" : std::string())
        << ", cloud height "
              << cloud.z_max - cloud.z_min << " m, dt = " << settings.dt << " s (Rayleigh "
              << dt_r << " s), " << std::llround(time.end_time / settings.dt)
              << " steps, output in " << output.folder << std::endl;
    dem::DemOutput out(output.folder, output);
    dem::ProgressReporter progress(log, output.progress_interval, time.end_time);
    dem::run_until(sim, time.end_time, &out, &progress);
    progress.finish(sim.time(), sim.step_count());
    const dem::Vec3 f = sim.wall(0).force();  // a sum over the ranks
    const double weight = sim.total_mass() * -time.gravity.z, energy = sim.kinetic_energy();
    log << "floor force " << -f.z << " N against weight " << weight << " N; kinetic energy "
        << energy << " J; " << out.n_frames() << " frames in " << output.folder << "/scene.pvd"
        << std::endl;
    return dem::kExitSuccess;
  });
}
