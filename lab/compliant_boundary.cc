#include "lab/compliant_boundary.h"
#include "dem/constants.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "dem/errors.h"
#include "dem/simulation.h"
#include "io/vtk_writer.h"

namespace coupling {

using dem::Vec3;

namespace {
using dem::kPi;

}  // namespace

struct CompliantBoundary::Plate {
  bool top = false;
  std::unique_ptr<fem::ElasticPlate> fe;
  std::unique_ptr<PlateCoupling> coupling;
  bool due = false;  // this step is a coupling step of the plate
};

CompliantBoundary::CompliantBoundary(const CompliantSettings& s, const dem::DirectShearConfig& cfg)
    : s_(s) {
  s_.material.validate("Boundary/plate material");
  if (s_.interval < 1) throw std::invalid_argument("Boundary/coupling interval must be >= 1 step");
  if (!(s_.divergence_fraction > 0.0)) throw std::invalid_argument("Boundary/divergence fraction must be positive");
  // Rigid plates keep the FE surface as their (rigid) wall mesh, so that one prepared specimen
  // can be sheared with rigid and compliant plates alike; nothing is coupled.
  const fem::ElasticMaterial fe_material = s_.material.rigid() ? fem::ElasticMaterial::named("steel") : s_.material;
  const double d_max = *std::max_element(cfg.diameters.begin(), cfg.diameters.end());
  for (bool top : {false, true}) {
    if ((top && !s_.top) || (!top && !s_.bottom)) continue;
    fem::PlateMeshSpec spec;
    spec.plate = cfg.plate_defaults;
    spec.plate.type = top ? cfg.top_plate : cfg.bottom_plate;
    if (spec.plate.type == "F") spec.plate.type = "N";  // the glued balls ride on a flat plate
    if (spec.plate.type == "STL")
      throw std::invalid_argument("Boundary/model = compliant: STL plates have no FE volume; give "
                                  "Boundary/mesh file (a .msh volume mesh) or use N, R, T, S, F plates");
    spec.plate.diameter = top ? cfg.diameter - 2.0 * cfg.cap_clearance : cfg.diameter;
    spec.plate.d_max = d_max;
    spec.thickness = s_.thickness;
    spec.cell_size = s_.cell_size;
    spec.layers = s_.layers;
    spec.degree = s_.degree;
    spec.mesh_file = s_.mesh_file;
    spec.validate("Boundary");
    auto p = std::make_unique<Plate>();
    p->top = top;
    p->fe = std::make_unique<fem::ElasticPlate>(spec, fe_material, fem::PlateSupport::back_face_fixed,
                                                top ? "Boundary (top plate)" : "Boundary (bottom plate)");
    plates_.push_back(std::move(p));
  }
}

CompliantBoundary::~CompliantBoundary() = default;

void CompliantBoundary::configure(dem::DirectShearConfig& cfg) const {
  for (const auto& p : plates_) (p->top ? cfg.top_surface : cfg.bottom_surface) = p->fe->surface();
}

void CompliantBoundary::attach(dem::DirectShear& test) {
  dem::Simulation& sim = test.simulation();
  sim_ = &sim;
  for (auto& p : plates_) {
    if (s_.material.rigid()) break;
    // The plate wall is the first wall attached to its body (lab/direct_shear.cc).
    p->coupling = std::make_unique<PlateCoupling>(*p->fe, sim, p->top ? test.cap_wall() : test.bottom_wall(),
                                                  p->top ? test.cap_body() : test.lower_body(), 0, p->top,
                                                  s_.interval);
  }
  if (!plates_.empty() && !s_.material.rigid()) {
    check_stability(test);
    sim.add_hook(dem::StepPhase::coupling, [this](dem::Simulation& s) { step(s); });
  }
  test.set_add_on(std::shared_ptr<dem::DirectShearAddOn>(this, [](dem::DirectShearAddOn*) {}));
}

void CompliantBoundary::check_stability(const dem::DirectShear& test) {
  const dem::DirectShearConfig& cfg = test.config();
  // Smallest vertex stiffness 1 / C_vv over a sample of base-face vertices: unit loads
  // along -z (into the plate), one solve each.
  double k_surface = 1e300;
  int n_timed = 0;
  const auto t_start = std::chrono::steady_clock::now();
  for (auto& p : plates_) {
    const dem::TriangleMesh& m = p->fe->surface();
    const std::size_t n = m.vertices.size();
    std::vector<Vec3> f(n);
    const std::size_t samples = std::min<std::size_t>(8, n);
    for (std::size_t k = 0; k < samples; ++k) {
      const std::size_t v = (k * 7919 + 13) % n;
      std::fill(f.begin(), f.end(), Vec3{});
      f[v] = {0, 0, -1.0};
      p->fe->solve(f);
      ++n_timed;
      const double u = std::fabs(p->fe->surface_displacements()[v].z);
      if (u > 0.0) k_surface = std::min(k_surface, 1.0 / u);
    }
    std::fill(f.begin(), f.end(), Vec3{});
    p->fe->solve(f);  // back to the unloaded state
  }
  stability_.solve_ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count() /
                        std::max(1, n_timed + static_cast<int>(plates_.size()));
  // A strong contact on the plate: force 10 sigma_n d_max^2, smallest sphere (the stiffest
  // oscillator), Hertz k = (6 F R E*^2)^(1/3) with the particle-plate E* of the DEM contact.
  const double d_min = *std::min_element(cfg.diameters.begin(), cfg.diameters.end());
  const double d_max = *std::max_element(cfg.diameters.begin(), cfg.diameters.end());
  const double r = 0.5 * d_min;
  const double e_star = dem::effective_modulus(cfg.particle.youngs_modulus, cfg.particle.poisson_ratio,
                                               cfg.plate.youngs_modulus, cfg.plate.poisson_ratio);
  const double force = 10.0 * cfg.normal_stress * d_max * d_max;
  const double kc = std::cbrt(6.0 * force * r * e_star * e_star);
  const double mass = cfg.particle.density * 4.0 / 3.0 * kPi * r * r * r;
  const double e = std::min(0.999, dem::harmonic_mean(cfg.particle.restitution, cfg.plate.restitution));
  CouplingStability& st = stability_;
  st.surface_stiffness = k_surface;
  st.contact_stiffness = kc;
  st.ratio = kc / k_surface;
  st.contact_frequency = std::sqrt(kc / mass);
  st.damping_ratio = -dem::restitution_beta(e);
  // The surface follows the loads with an effective lag of 1.5 intervals (the interval mean
  // is centred half an interval back, the motion to it takes one interval). A lagged
  // compliant support adds damping while omega_c t_lag < pi and removes it beyond, so the
  // interval must keep 1.5 tau omega_c < pi (docs/coupling.md).
  st.max_interval_time = kPi / (1.5 * st.contact_frequency);
  st.max_interval = static_cast<int>(std::floor(st.max_interval_time / sim_->dt()));
  if (st.ratio >= 1.0)
    throw std::invalid_argument(
        "Boundary: the plate surface (vertex stiffness " + std::to_string(k_surface) +
        " N/m) is softer than a particle contact on it (" + std::to_string(kc) +
        " N/m); the staggered quasi-static coupling needs contact / surface stiffness < 1: use a finer "
        "Boundary/cell size or a stiffer plate");
  if (s_.interval > st.max_interval)
    throw std::invalid_argument(
        "Boundary/coupling interval = " + std::to_string(s_.interval) +
        " steps breaks the stability limit: the surface lag 1.5 x interval x dt must stay below "
        "pi / omega_c = " + std::to_string(1.5 * st.max_interval_time) + " s (omega_c = " +
        std::to_string(st.contact_frequency) + " rad/s of the smallest sphere on the plate), i.e. at most " +
        std::to_string(st.max_interval) + " steps here");
}

// On a coupling step the plates are solved at the same time when the run is distributed:
// plate k (in the order of plates_) on rank k mod P, its result then broadcast from there
// (every rank holds the same vertex loads, so the solve is the one every rank would make).
// Serial, each plate is solved in turn; the order of the solves does not change a result.
void CompliantBoundary::step(dem::Simulation& sim) {
  bool any = false;
  for (auto& p : plates_) {
    p->due = p->coupling && p->coupling->accumulate(sim);
    any = any || p->due;
  }
  if (!any) return;
  dem::Domain& domain = sim.domain();
  for (std::size_t k = 0; k < plates_.size(); ++k) {
    Plate& p = *plates_[k];
    if (p.due && static_cast<int>(k % static_cast<std::size_t>(domain.size())) == domain.rank()) p.coupling->solve();
  }
  for (std::size_t k = 0; k < plates_.size(); ++k) {
    Plate& p = *plates_[k];
    if (!p.due) continue;
    if (domain.distributed()) {
      const int root = static_cast<int>(k % static_cast<std::size_t>(domain.size()));
      std::vector<double> state = p.fe->solution_state();  // this rank's, sized for the plate
      domain.broadcast(state.data(), state.size(), root);
      if (root != domain.rank()) p.fe->set_solution_state(state);
    }
    p.coupling->finish(sim);
    check_divergence(sim, *p.coupling);
  }
}

void CompliantBoundary::check_divergence(const dem::Simulation& sim, const PlateCoupling& c) const {
  const double umax = c.max_displacement();
  if (std::isfinite(umax) && umax <= s_.divergence_fraction * s_.thickness) return;
  std::ostringstream m;
  m << "compliant boundary: the " << (c.flipped() ? "cap" : "bottom") << " plate's displacement reached "
    << umax * 1e3 << " mm (Boundary/divergence fraction x thickness = " << s_.divergence_fraction * s_.thickness * 1e3
    << " mm) at t = " << sim.time() << " s, step " << sim.step_count()
    << ": the coupled solution diverged or the plate is far too soft (contact / surface stiffness g = "
    << stability_.ratio << "; interval " << s_.interval << " of at most " << stability_.max_interval
    << " steps); the last checkpoint is kept";
  throw dem::SimulationError(m.str());
}

std::string CompliantBoundary::describe() const {
  std::ostringstream o;
  const char* sep = "";
  for (const auto& p : plates_) {
    o << sep << (p->top ? "cap plate: " : "bottom plate: ") << p->fe->n_cells() << " cells, " << p->fe->n_dofs()
      << " DoFs, surface " << p->fe->surface().vertices.size() << " vertices / " << p->fe->surface().n_triangles()
      << " triangles";
    sep = "\n";
  }
  if (!s_.material.rigid()) o << sep << "FE solve " << stability_.solve_ms << " ms (mean of the stability check's solves)";
  return o.str();
}

double CompliantBoundary::interface_work() const {
  double w = 0.0;
  for (const auto& p : plates_) w += p->coupling ? p->coupling->interface_work() : 0.0;
  return w;
}

double CompliantBoundary::strain_energy() const {
  double e = 0.0;
  for (const auto& p : plates_) e += p->coupling ? p->coupling->strain_energy() : 0.0;
  return e;
}

double CompliantBoundary::max_displacement() const {
  double m = 0.0;
  for (const auto& p : plates_) m = std::max(m, p->coupling ? p->coupling->max_displacement() : 0.0);
  return m;
}

std::size_t CompliantBoundary::n_solves() const {
  std::size_t n = 0;
  for (const auto& p : plates_) n += p->coupling ? p->coupling->n_solves() : 0;
  return n;
}

std::size_t CompliantBoundary::n_refined() const {
  std::size_t n = 0;
  for (const auto& p : plates_) n += p->coupling ? p->coupling->n_refined() : 0;
  return n;
}

double CompliantBoundary::solve_seconds() const {
  double t = 0.0;
  for (const auto& p : plates_) t += p->coupling ? p->coupling->solve_seconds() : 0.0;
  return t;
}

const PlateCoupling* CompliantBoundary::plate(bool top) const {
  for (const auto& p : plates_)
    if (p->top == top) return p->coupling.get();
  return nullptr;
}

std::vector<std::string> CompliantBoundary::csv_columns() const {
  return {"plate_max_displacement_um", "plate_interface_work_J", "plate_strain_energy_J",
          "bottom_plate_deflection_um", "cap_plate_deflection_um"};
}

std::vector<double> CompliantBoundary::csv_values() const {
  const PlateCoupling* b = plate(false);
  const PlateCoupling* c = plate(true);
  return {max_displacement() * 1e6, interface_work(), strain_energy(),
          b ? b->max_normal_deflection() * 1e6 : 0.0, c ? c->max_normal_deflection() * 1e6 : 0.0};
}

std::vector<std::string> CompliantBoundary::write_frame(const std::string& folder, const std::string& stem,
                                                        std::size_t frame) {
  std::vector<std::string> files;
  if (!sim_) return files;
  for (const auto& p : plates_) {
    if (!p->coupling) continue;
    char num[32];
    std::snprintf(num, sizeof num, "_%06zu.vtu", frame);
    const std::string rel = stem + (p->top ? "fe_cap_plate" : "fe_bottom_plate") + num;
    p->fe->write_vtu(folder + "/" + rel, p->coupling->plate_rotation(*sim_), p->coupling->plate_translation(*sim_));
    files.push_back(rel);
  }
  return files;
}

std::vector<std::pair<std::string, std::string>> CompliantBoundary::parameters() const {
  // The shortest text that reads back as the same double.
  auto num = [](double v) {
    char buf[64];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
  };
  return {{"Boundary/model", "compliant"},
          {"Boundary/plates", s_.top && s_.bottom ? "both" : s_.top ? "top" : "bottom"},
          {"Boundary/plate material", s_.material.name},
          {"Boundary/Young's modulus", num(s_.material.youngs_modulus)},
          {"Boundary/Poisson's ratio", num(s_.material.poisson_ratio)},
          {"Boundary/thickness", num(s_.thickness)},
          {"Boundary/cell size", num(s_.cell_size)},
          {"Boundary/layers", std::to_string(s_.layers)},
          {"Boundary/degree", std::to_string(s_.degree)},
          {"Boundary/coupling interval", std::to_string(s_.interval)},
          {"Boundary/mesh file", s_.mesh_file}};
}

std::string CompliantBoundary::save_state() const {
  std::ostringstream o;
  o << "compliant " << plates_.size() << "\n";
  for (const auto& p : plates_)
    if (p->coupling) o << p->coupling->save_state();
  return o.str();
}

void CompliantBoundary::load_state(const std::string& s) {
  std::istringstream in(s);
  std::string tag;
  std::size_t n = 0;
  in >> tag >> n;
  if (!in || tag != "compliant" || n != plates_.size())
    throw dem::InputError("checkpoint: its compliant boundary state does not match this run's plates");
  for (auto& p : plates_)
    if (p->coupling) p->coupling->load_state(in);
}

}  // namespace coupling
