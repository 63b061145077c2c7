#include "io/parameters.h"

#include <deal.II/base/exceptions.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/patterns.h>

#include <fstream>
#include <cctype>
#include <sstream>

#include "dem/errors.h"

namespace dem {

using dealii::ParameterHandler;
namespace Patterns = dealii::Patterns;

namespace {


// Shortest faithful text of a default value (std::to_string prints 0.096300).
std::string fmt(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

Vec3 parse_vec(const std::string& text, const std::string& entry) {
  std::istringstream s(text);
  Vec3 v;
  char c1 = 0, c2 = 0;
  if (!(s >> v.x >> c1 >> v.y >> c2 >> v.z) || c1 != ',' || c2 != ',')
    throw InputError("entry '" + entry + "' = '" + text + "' is not a vector 'x, y, z'");
  return v;
}

// Collapses a deal.II exception text into one line.
std::string one_line(const std::string& text) {
  std::string s;
  for (const char c : text) {
    const bool space = std::isspace(static_cast<unsigned char>(c));
    if (space && (s.empty() || s.back() == ' ')) continue;
    s += space ? ' ' : c;
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

void TimeParameters::declare_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Time");
  prm.declare_entry("time step", "0", Patterns::Double(0.0, 1.0),
                    "Time step (s). 0 selects 'safety factor' x the Rayleigh time step; a "
                    "value above the Rayleigh step is refused.");
  prm.declare_entry("safety factor", "0.2", Patterns::Double(1e-6, 1.0),
                    "Fraction of the Rayleigh time step used when 'time step' is 0 (-).");
  prm.declare_entry("end time", "0.5", Patterns::Double(0.0, 1e6), "Simulated time (s).");
  prm.declare_entry("gravity", "0, 0, -9.81",
                    Patterns::List(Patterns::Double(), 3, 3, ","),
                    "Gravitational acceleration vector (m/s2).");
  prm.declare_entry("neighbour skin", "0", Patterns::Double(0.0, 1.0),
                    "Verlet list skin (m). 0 selects 0.3 x the largest particle radius.");
  prm.declare_entry("sort interval", "1000", Patterns::Integer(0, 100000000),
                    "Steps between re-sorts of particles by cell (0: never).");
  prm.declare_entry("rolling resistance", "none", Patterns::Selection("none|constant|epsd"),
                    "Rolling resistance model: none, constant torque (Ai et al. 2011 model A) "
                    "or elastic-plastic spring (EPSD, model C).");
  prm.leave_subsection();
}

void TimeParameters::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Time");
  time_step = prm.get_double("time step");
  safety_factor = prm.get_double("safety factor");
  end_time = prm.get_double("end time");
  gravity = parse_vec(prm.get("gravity"), "Time/gravity");
  skin = prm.get_double("neighbour skin");
  sort_interval = prm.get_integer("sort interval");
  const std::string r = prm.get("rolling resistance");
  rolling = r == "constant" ? RollingModel::constant_torque
                            : (r == "epsd" ? RollingModel::epsd : RollingModel::none);
  prm.leave_subsection();
}

void MaterialParameters::declare_parameters(ParameterHandler& prm, const std::string& name,
                                            const Material& d) {
  prm.enter_subsection("Material " + name);
  prm.declare_entry("Young's modulus", fmt(d.youngs_modulus),
                    Patterns::Double(1e3, 1e13), "Young's modulus E (Pa).");
  prm.declare_entry("Poisson's ratio", fmt(d.poisson_ratio),
                    Patterns::Double(-0.99, 0.5), "Poisson's ratio nu (-).");
  prm.declare_entry("density", fmt(d.density), Patterns::Double(0.0, 1e5),
                    "Density (kg/m3); ignored for walls.");
  prm.declare_entry("restitution", fmt(d.restitution), Patterns::Double(0.01, 1.0),
                    "Coefficient of restitution e (-); pairs mix by harmonic mean.");
  prm.declare_entry("friction", fmt(d.friction), Patterns::Double(0.0, 10.0),
                    "Sliding friction coefficient mu (tangent, -); pairs mix by harmonic mean, "
                    "except in direct_shear, where the box and plate values are the "
                    "particle-wall interface coefficients themselves.");
  prm.declare_entry("rolling friction", fmt(d.rolling_friction),
                    Patterns::Double(0.0, 10.0),
                    "Rolling resistance coefficient mu_r (-), used when a rolling model is on.");
  prm.leave_subsection();
}

Material MaterialParameters::parse_parameters(ParameterHandler& prm, const std::string& name) {
  Material m;
  m.name = name;
  prm.enter_subsection("Material " + name);
  m.youngs_modulus = prm.get_double("Young's modulus");
  m.poisson_ratio = prm.get_double("Poisson's ratio");
  m.density = prm.get_double("density");
  m.restitution = prm.get_double("restitution");
  m.friction = prm.get_double("friction");
  m.rolling_friction = prm.get_double("rolling friction");
  prm.leave_subsection();
  return m;
}

void OutputParameters::declare_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Output");
  prm.declare_entry("folder", "output", Patterns::Anything(),
                    "Output folder (created if missing).");
  prm.declare_entry("overwrite", "false", Patterns::Bool(),
                    "Allow writing into a non-empty output folder.");
  prm.declare_entry("vtk interval", "0.01", Patterns::Double(0.0, 1e6),
                    "Simulated time between VTK frames (s); 0 writes only the last frame.");
  prm.declare_entry("csv interval", "0.001", Patterns::Double(0.0, 1e6),
                    "Simulated time between CSV rows (s); 0 writes every step.");
  prm.declare_entry("write contacts", "true", Patterns::Bool(),
                    "Write the contact force network (.vtp) with each VTK frame.");
  prm.declare_entry("contacts above mean only", "false", Patterns::Bool(),
                    "Keep only contacts whose normal force exceeds the mean.");
  prm.declare_entry("progress interval", "2", Patterns::Double(0.0, 1e6),
                    "Wall-clock seconds between progress lines (0: none).");
  prm.leave_subsection();
}

void OutputParameters::parse_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Output");
  folder = prm.get("folder");
  overwrite = prm.get_bool("overwrite");
  vtk_interval = prm.get_double("vtk interval");
  csv_interval = prm.get_double("csv interval");
  write_contacts = prm.get_bool("write contacts");
  contacts_above_mean_only = prm.get_bool("contacts above mean only");
  progress_interval = prm.get_double("progress interval");
  prm.leave_subsection();
}

void read_parameter_file(ParameterHandler& prm, const std::string& path) {
  std::ifstream file(path);
  if (!file) throw InputError(path + ": cannot open parameter file");
  // "include other.prm" with a relative path names a file next to this one (deal.II itself
  // would look in the working directory). Lines keep their numbers for the error messages.
  const std::string dir = path.find('/') == std::string::npos ? "" : path.substr(0, path.rfind('/') + 1);
  std::string text, line;
  while (std::getline(file, line)) {
    const std::size_t a = line.find_first_not_of(" \t");
    if (!dir.empty() && a != std::string::npos && line.compare(a, 8, "include ") == 0) {
      const std::size_t b = line.find_first_not_of(" \t", a + 8);
      if (b != std::string::npos && line[b] != '/') line = line.substr(0, b) + dir + line.substr(b);
    }
    text += line + "\n";
  }
  std::istringstream in(text);
  try {
    prm.parse_input(in, path, "", false);
  } catch (const dealii::ExceptionBase& e) {
    std::ostringstream info;
    e.print_info(info);
    std::string msg = one_line(info.str());
    if (msg.rfind(path, std::string::npos) == std::string::npos) msg = path + ": " + msg;
    throw InputError(msg);
  }
}

void print_parameter_reference(const ParameterHandler& prm, std::ostream& out) {
  prm.print_parameters(out, ParameterHandler::OutputStyle::PRM);
}

void write_resolved_parameters(const ParameterHandler& prm, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw InputError(path + ": cannot write the resolved parameters");
    prm.print_parameters(out, ParameterHandler::OutputStyle::ShortPRM);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError(path + ": cannot write the resolved parameters");
}

}  // namespace dem
