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
#include "dem/mpi_domain.h"
#include "dem/errors.h"
#include "io/number_format.h"
#include "io/parameters.h"
#include "io/resources.h"
#include "io/vtk_writer.h"
#include "scenarios/common/run_main.h"
#include "scenarios/direct_shear/direct_shear_parameters.h"

namespace {

using scenarios::RunInputs;
using scenarios::TestingPoint;
volatile std::sig_atomic_t g_stop = 0;  // set by SIGINT / SIGTERM; polled by the run loop
void on_signal(int) { g_stop = 1; }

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

// The apparatus of a run: the FE plates first (their surfaces become the plate walls and the
// particle-plate contact takes the FE material's E and nu), then the box and specimen, all
// checked before any output is written; errors name the file.
struct Apparatus {
  std::unique_ptr<coupling::CompliantBoundary> compliant;
  std::unique_ptr<dem::DirectShear> test;
};

Apparatus build_apparatus(const RunInputs& in, const std::shared_ptr<dem::Domain>& domain) {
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
    a.test = std::make_unique<dem::DirectShear>(cfg, domain);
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

// The output folder made ready by rank 0 before any rank writes in it (distributed).
void prepare_folder(dem::Domain& domain, const std::string& folder, bool overwrite) {
  if (domain.rank() == 0) dem::prepare_output_folder(folder, overwrite);
  domain.max(0.0);
}

// --mohr-coulomb: prepare once (or take the given specimen), shear it at each normal stress
// and fit the Mohr-Coulomb line through the peaks.
int run_mohr_coulomb(const RunInputs& in, RunControl& control, const std::shared_ptr<dem::Domain>& domain) {
  const auto stop = [&] { return control.stop(); };
  std::string spec = in.specimen;
  if (spec.empty()) {
    dem::DirectShearConfig prep = in.cfg;
    prep.shear_displacement = prep.record_interval;  // stop right after consolidation
    dem::DirectShear first(prep, domain);
    if (!first.run(in.out.folder, in.out, in.ckpt_minutes, stop, std::cout, false)) return dem::kExitInterrupted;
    spec = in.out.folder + "/specimen.ckpt";
  }
  std::vector<double> sig, tau;
  for (double s : in.stresses) {
    const std::string sub = in.out.folder + "/sigma_" + std::to_string(static_cast<long>(s / 1000)) + "kPa";
    prepare_folder(*domain, sub, in.out.overwrite);
    dem::DirectShearConfig c = in.cfg;
    c.normal_stress = s;
    dem::DirectShear t(c, domain);
    t.load_specimen(spec);
    std::cout << "direct_shear: shearing the specimen at " << s * 1e-3 << " kPa into " << sub << std::endl;
    if (!t.run(sub, in.out, in.ckpt_minutes, stop, std::cout, false)) return dem::kExitInterrupted;
    sig.push_back(s * 1e-3);
    tau.push_back(report_curve(sub + "/shear.csv", c, in.lab_table, std::cout));
  }
  const analysis::MohrCoulombFit fit = analysis::fit_mohr_coulomb(sig, tau);
  std::cout << "analysis: Mohr-Coulomb over " << fit.n << " normal stresses: phi' = " << fit.phi_deg
            << " deg, intercept " << fit.cohesion_kPa << " kPa (r^2 = " << fit.r_squared << ")" << std::endl;
  if (domain->rank() == 0)
    std::ofstream(in.out.folder + "/mohr_coulomb.txt") << "phi_deg " << fit.phi_deg << "\nintercept_kPa "
                                                      << fit.cohesion_kPa << "\nr_squared " << fit.r_squared << "\n";
  return dem::kExitSuccess;
}

// The FE solves' share of the run's wall time; distributed, the plates are solved on
// different ranks (CompliantBoundary::step) and the time is the busiest rank's (a collective:
// every rank calls this).
void report_compliant(const coupling::CompliantBoundary& c, dem::Domain& domain, double wall) {
  const double fe = domain.max(c.solve_seconds());
  std::cout << "direct_shear: compliant plates: " << c.n_solves() << " FE solves (" << c.n_refined()
            << " with iterative refinement), " << fe << " s" << (domain.distributed() ? " (the busiest rank's)" : "")
            << " of " << wall << " s wall time (" << 100.0 * fe / std::max(wall, 1e-9) << " %)" << std::endl;
}

constexpr const char* kUsage =
    "direct_shear [file.prm] [--restart | --preview | --mohr-coulomb] | --print-parameters";

}  // namespace

int main(int argc, char** argv) {
  dem::MpiSession mpi(argc, argv);  // under mpirun: the spheres are shared among the ranks
  dealii::ParameterHandler prm;
  scenarios::declare_direct_shear_parameters(prm);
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
  return scenarios::run_main_mpi("direct_shear", mpi, [&]() -> int {
    const std::shared_ptr<dem::Domain> domain = dem::make_domain();
    const RunInputs in = scenarios::read_direct_shear_inputs(prm, cl.prm_file);
    const std::string ckpt = in.out.folder + "/checkpoint.ckpt";
    if (restart && !std::ifstream(ckpt))
      throw dem::InputError("--restart: no checkpoint '" + ckpt + "' (Output/folder = '" + in.out.folder + "')");
    if (in.boundary && mohr)
      throw dem::InputError("--mohr-coulomb shears with the rigid boundary model only (Boundary/model = rigid)");
    Apparatus a = build_apparatus(in, domain);
    dem::DirectShear& test = *a.test;
    if (preview) {
      prepare_folder(*domain, in.out.folder, in.out.overwrite);
      if (domain->rank() == 0) dem::write_mesh_vtp(in.out.folder + "/geometry.vtp", test.preview_geometry(), {});
      std::cout << "direct_shear: geometry written to " << in.out.folder << "/geometry.vtp" << std::endl;
      return dem::kExitSuccess;
    }
    if (!restart) {
      prepare_folder(*domain, in.out.folder, in.out.overwrite);
      if (domain->rank() == 0) dem::write_resolved_parameters(prm, in.out.folder + "/parameters.prm");
    }
    RunControl control(in);
    if (mohr) return run_mohr_coulomb(in, control, domain);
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
      report_compliant(*a.compliant, test.simulation().domain(),
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count());
    if (!finished) return dem::kExitInterrupted;
    report_curve(in.out.folder + "/shear.csv", in.cfg, in.lab_table, std::cout, false);
    std::cout << "direct_shear: done; " << in.out.folder << "/shear.csv, " << in.out.folder << "/scene.pvd" << std::endl;
    return dem::kExitSuccess;
  });
}
