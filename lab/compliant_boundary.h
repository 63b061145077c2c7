#pragma once
// Compliant boundary plates for the direct shear test: deal.II elastic plates (fem/) whose
// particle-facing FE surface is the DEM wall mesh of the bottom plate and of the cap plate.
//
// Each plate is coupled by a PlateCoupling (coupling/plate_coupling.h: quasi-static FE, one
// factorisation reused, sub-cycled); the plates ride on their rigid bodies (the lower box,
// the cap). This header is deal.II-free.
#include <memory>
#include <string>
#include <vector>

#include "lab/direct_shear.h"
#include "coupling/plate_coupling.h"
#include "fem/elastic_plate.h"

namespace coupling {

struct CompliantSettings {
  fem::ElasticMaterial material = fem::ElasticMaterial::named("steel");
  double thickness = 5e-3;   // m
  double cell_size = 0.0;    // m; 0: automatic
  int layers = 2;            // elements through the thickness
  int degree = 1;            // FE degree
  int interval = 10;         // DEM steps per coupling step (sub-cycling ratio)
  bool top = true, bottom = true;  // which plates are compliant
  std::string mesh_file;     // optional .msh volume mesh for both plates
  // Stop the run when the largest plate displacement exceeds this fraction of the plate
  // thickness (a diverged or unphysical coupled solution).
  double divergence_fraction = 0.5;
};

// Estimates used by the stability check (see docs/coupling.md).
struct CouplingStability {
  double surface_stiffness = 0.0;  // smallest sampled vertex stiffness 1 / C_vv of the plates (N/m)
  double contact_stiffness = 0.0;  // Hertz stiffness of a strong contact on the plate (N/m)
  double ratio = 0.0;              // g = contact / surface stiffness
  double contact_frequency = 0.0;  // omega_c = sqrt(k_c / m) of the smallest particle (rad/s)
  double damping_ratio = 0.0;      // zeta of the particle-plate contact
  double max_interval_time = 0.0;  // (4/3) zeta / (g omega_c) (s)
  int max_interval = 0;            // in steps
  double solve_ms = 0.0;           // mean time of one FE solve measured by the check (ms)
};

class CompliantBoundary : public dem::DirectShearAddOn {
 public:
  // Builds the FE plates for the plates of `cfg` (same shapes as the rigid DEM plates).
  // Throws std::invalid_argument / std::runtime_error on bad input (naming the parameter).
  CompliantBoundary(const CompliantSettings& s, const dem::DirectShearConfig& cfg);
  ~CompliantBoundary() override;

  // Puts the FE surfaces into the configuration (before constructing the DirectShear).
  void configure(dem::DirectShearConfig& cfg) const;
  // Connects to a DirectShear built from that configuration: tracks the plate walls' vertex
  // loads, installs the per-step coupling and registers as its add-on. Checks the coupling
  // interval against the stability limit; throws std::invalid_argument naming
  // "Boundary/coupling interval" and the limit when it is broken.
  void attach(dem::DirectShear& test);

  const CouplingStability& stability() const { return stability_; }
  std::size_t n_plates() const { return plates_.size(); }
  // One line per plate: FE cells, DoFs, surface vertices and triangles, mean solve time.
  std::string describe() const;
  // Work done by the particles on the plates' deformation (J), the strain energy stored in
  // the plates at the last coupling step (J), and the largest plate displacement (m).
  double interface_work() const;
  double strain_energy() const;
  double max_displacement() const;
  std::size_t n_solves() const;
  std::size_t n_refined() const;  // of those, solves that needed one step of iterative refinement
  double solve_seconds() const;
  // The coupling of the cap (top) or bottom plate; null when that plate is rigid.
  const PlateCoupling* plate(bool top) const;

  // The per-step coupling (installed by attach as a step hook).
  void step(dem::Simulation& sim);

  // DirectShearAddOn
  std::vector<std::string> csv_columns() const override;
  std::vector<double> csv_values() const override;
  std::vector<std::string> write_frame(const std::string& folder, const std::string& stem,
                                       std::size_t frame) override;
  std::string save_state() const override;
  void load_state(const std::string& s) override;
  // Every Boundary entry that shapes the trajectory (model, plates, plate material, E, nu,
  // thickness, cell size, layers, degree, coupling interval, mesh file). The
  // divergence fraction is left out: it only decides when a run is stopped, and a restart
  // may tighten or relax it.
  std::vector<std::pair<std::string, std::string>> parameters() const override;

 private:
  struct Plate;
  void check_stability(const dem::DirectShear& test);
  void check_divergence(const dem::Simulation& sim, const PlateCoupling& c) const;

  CompliantSettings s_;
  std::vector<std::unique_ptr<Plate>> plates_;
  dem::Simulation* sim_ = nullptr;
  CouplingStability stability_;
};

}  // namespace coupling
