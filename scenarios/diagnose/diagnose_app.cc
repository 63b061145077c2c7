#include "scenarios/diagnose/diagnose_app.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include "analysis/csv_fields.h"
#include "analysis/lab_data.h"
#include "dem/errors.h"
#include "io/number_format.h"
#include "io/output.h"
#include "io/resources.h"
#include "scenarios/diagnose/diagnose_report.h"

namespace diagnose {

using namespace analysis;
namespace P = dealii::Patterns;
namespace fs = std::filesystem;

void declare_parameters(dealii::ParameterHandler& prm) {
  prm.enter_subsection("Diagnosis");
  prm.declare_entry("baseline", "", P::Anything(), "Baseline direct_shear .prm (relative to this file).");
  prm.declare_entry("effect library", "effects.lib", P::Anything(), "Effect library (relative to this file; format in docs/diagnosis.md).");
  prm.declare_entry("effects", "", P::Anything(), "Comma-separated effect names to try (empty: all of the library).");
  prm.declare_entry("grid points", "4", P::Integer(2, 50), "Magnitudes per effect, evenly spaced on its prior scale.");
  prm.declare_entry("seed", "1", P::Integer(0), "Particles/seed of the diagnosis's specimen.");
  prm.declare_entry("jobs", "2", P::Integer(1, 256), "Simulations run at the same time.");
  prm.declare_entry("ranks per simulation", "1", P::Integer(1, 1024),
                    "MPI ranks of each simulation (mpirun -np N direct_shear; 1: serial). jobs x ranks processes run at once; "
                    "a run on N > 1 ranks is its own realisation, cached apart from the serial one.");
  prm.declare_entry("cache folder", "", P::Anything(), "Cache of simulation runs (empty: <output folder>/../diagnose_cache).");
  prm.declare_entry("result store", "", P::Anything(),
                    "A result store (relative to this file; docs/diagnosis.md, \"Result store\"): finished simulations, "
                    "keyed like the cache; a run found there is not simulated (empty: none).");
  prm.declare_entry("record results", "false", P::Bool(),
                    "Add every simulation that succeeds to the result store file (merged, written atomically).");
  prm.declare_entry("realise", "true", P::Bool(), "Re-run the best effect at its calibrated magnitude.");
  prm.declare_entry("executable", "", P::Anything(), "direct_shear executable (empty: the one built with this program).");
  prm.declare_entry("method", "grid", P::Selection("grid|ensemble"),
                    "grid: one seed per grid magnitude, linear interpolation, Akaike weights; ensemble: seed ensembles, "
                    "noise model, quadratic emulators, implausibility and evidence (docs/diagnosis.md).");
  prm.leave_subsection();
  prm.enter_subsection("Ensemble");
  prm.declare_entry("noise seeds", "20", P::Integer(1, 100000), "Baseline seeds of the noise model per normal stress (at least 20).");
  prm.declare_entry("held-out seeds", "10", P::Integer(1, 100000), "Further baseline seeds, averaged in sets of n replicates: the null data sets of the no-effect threshold.");
  prm.declare_entry("seeds", "6", P::Integer(1, 100000), "Seeds per design point (the first noise seeds: common random numbers).");
  prm.declare_entry("magnitudes", "5", P::Integer(1, 1000), "Design magnitudes per effect, evenly spaced on its prior scale (at least 5).");
  prm.declare_entry("first seed", "1", P::Integer(0), "Particles/seed of the first noise seed.");
  prm.declare_entry("false attribution rate", "0.05", P::Double(0, 1), "Rate at which no-effect data are attributed to an effect (sets the threshold).");
  prm.declare_entry("principal components", std::to_string(kDefaultPrincipalComponents), P::Integer(0, 100),
                    "Whitened principal-component scores of the resampled stress and vertical curves per normal stress, beside the features (0: none).");
  prm.declare_entry("realise seeds", "8", P::Integer(0, 100000),
                    "Seeds on which an attributed effect is re-run at its calibrated magnitude for the realised shrink (0: not realised; at most the noise seeds).");
  prm.declare_entry("discrepancy", "", P::Anything(),
                    "Model discrepancy per curve feature at every stress, 'feature offset sd, ...' as fractions of the "
                    "baseline mean (e.g. 'peak -0.05 0.03': the lab's peak is the model's 5 % lower, +- 3 %); empty: none.");
  prm.declare_entry("reference baseline", "", P::Anything(),
                    "Lab diagnoses: a reference model (a larger specimen of the baseline's physics, relative to this file) "
                    "whose baseline seeds correct the library by their offset from the baseline's (empty: none).");
  prm.declare_entry("reference seeds", "8", P::Integer(2, 100000), "Baseline seeds of the reference model per normal stress.");
  prm.declare_entry("reference result store", "", P::Anything(),
                    "The reference model's result store (relative to this file; empty: Diagnosis/result store).");
  prm.declare_entry("reference effect seeds", "0", P::Integer(0, 100000),
                    "Seeds (the first of the reference seeds, paired with them) on which each effect also runs at the "
                    "reference model, at one design magnitude, to scale its shift per stress (multi-fidelity rho); 0: the "
                    "constant offset alone (the effects shift both models alike).");
  prm.declare_entry("pair threshold", "none", P::Anything(),
                    "Log Bayes factor (a number >= 0) by which the best effect together with its best partner (additive "
                    "model) must beat the best effect alone for the answer 'a pair'; realised: where the pair has the "
                    "larger evidence, the best effect alone and the pair are run at their modes on the realise seeds "
                    "and the pair is the answer when its runs fit the data better by a likelihood ratio test at the "
                    "false attribution rate; none: never (the partner is reported).");
  prm.declare_entry("cap tilt", "false", P::Bool(), "Blind cases: the synthetic lab records the cap tilt (cap_tilt_rad) and the tilt features are observables.");
  prm.declare_entry("seed blocks", "false", P::Bool(),
                    "The emulators take the design's seeds as blocks: a seed's runs share one specimen at every magnitude, "
                    "so the emulated mean carries the seeds' mean offset (added to its covariance) and its lack of fit is "
                    "judged against the within-seed error; false: every design run independent.");
  prm.leave_subsection();
  prm.enter_subsection("Lab");
  prm.declare_entry("curves", "", P::Anything(), "Comma-separated lab curve CSV files, one per replicate (relative to this file).");
  prm.declare_entry("normal stresses", "50", P::Anything(), "Normal stress (kPa) of all curves, or one per curve.");
  prm.declare_entry("table rows", "", P::Anything(), "Table-only lab data: comma-separated designations of data/lab_tables.csv (e.g. N-50-D).");
  prm.declare_entry("table replicates", "3", P::Integer(2, 1000),
                    "Method ensemble: replicate tests behind each table row (Table 3.6: three per stress).");
  prm.declare_entry("table material", "ball_bearings", P::Selection("ball_bearings|sand"), "Material of the table rows.");
  prm.declare_entry("table", "", P::Anything(), "Lab table CSV (empty: data/lab_tables.csv of the source tree).");
  prm.declare_entry("findings", "", P::Anything(),
                    "Qualitative findings 'feature:+|-:text' separated by ';' (+: the lab value is larger than the simulated one).");
  prm.leave_subsection();
  prm.enter_subsection("Features");
  prm.declare_entry("stiffness window", "0.2", P::Double(1e-6, 1e3), "Initial stiffness window from the start (mm).");
  prm.declare_entry("residual window", "1.0", P::Double(1e-6, 1e3), "Residual stress window at the end (mm).");
  prm.declare_entry("dilation window", "0.5", P::Double(1e-6, 1e3), "Chord width of the dilation rate (mm).");
  prm.declare_entry("smoothing", "0.1", P::Double(0, 1e3), "Moving-average width before the features (mm).");
  prm.leave_subsection();
  prm.enter_subsection("Noise");
  prm.declare_entry("stress", "0.5", P::Double(0, 1e6), "Load-cell noise, one standard deviation (kPa).");
  prm.declare_entry("vertical", "0.005", P::Double(0, 1e3), "Vertical displacement transducer noise (mm).");
  prm.declare_entry("horizontal", "0.01", P::Double(0, 1e3), "Resolution of horizontal positions (mm).");
  prm.declare_entry("tilt", "1e-4", P::Double(0, 0.2), "Cap tilt gauge noise, one standard deviation (rad).");
  prm.declare_entry("min replicates", "3", P::Integer(2, 1000), "Fewer replicates: the scatter is the stated noise.");
  prm.leave_subsection();
  prm.enter_subsection("Blind");
  prm.declare_entry("cases", "0", P::Integer(0, 100000), "Blind cases (0: every effect once plus one no-effect case).");
  prm.declare_entry("replicates", "3", P::Integer(2, 100), "Synthetic lab replicates per case.");
  prm.declare_entry("first replicate seed", "101", P::Integer(0), "Particles/seed of the first replicate.");
  prm.declare_entry("rng seed", "2026", P::Integer(0), "Seed of the hidden draws and the noise.");
  prm.declare_entry("normal stress", "50", P::Double(1e-3, 1e6), "Normal stress of the blind cases (kPa).");
  prm.declare_entry("normal stresses", "", P::Anything(), "Method ensemble: comma-separated normal stresses (kPa) of the ensemble and the drawn cases (empty: normal stress).");
  prm.declare_entry("case list", "", P::Anything(), "Method ensemble: a fixed case list (relative to this file; format in docs/diagnosis.md) instead of random draws.");
  prm.leave_subsection();
  prm.enter_subsection("Output");
  prm.declare_entry("folder", "output/diagnose", P::Anything(), "Report folder.");
  prm.declare_entry("overwrite", "false", P::Bool(), "Replace an existing report folder.");
  prm.leave_subsection();
}

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, sep)) {
    const auto a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

std::string resolve(const std::string& dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(dir) / p).lexically_normal().string();
}

// The direct_shear beside this executable (installed), else where the build tree puts it.
std::string direct_shear_executable() {
  const fs::path build_tree = fs::path(dem::executable_folder()) / ".." / "direct_shear" / "direct_shear";
  std::error_code ec;
  return dem::sibling_executable("direct_shear", fs::weakly_canonical(build_tree, ec).string());
}

// Positive numbers of a comma-separated list entry (kPa).
std::vector<double> stress_list(const std::string& text, const std::string& entry, bool positive) {
  std::vector<double> out;
  for (const auto& x : split(text, ',')) {
    double v;
    if (!(std::istringstream(x) >> v) || (positive && !(v > 0)))
      throw InputError(entry + ": '" + x + (positive ? "' is not a positive number (kPa)" : "' is not a number"));
    out.push_back(v);
  }
  return out;
}

// 1 with a message when a blind check misses a pass mark, else 0. The top-1 message reads
// `top1_lead` top1 `top1_tail` the required mark.
int check_marks(double top1, const char* top1_lead, const char* top1_tail, double false_rate, const BlindLimits& limits) {
  if (limits.top1 >= 0 && top1 < limits.top1) {
    std::cerr << "blind: error: " << top1_lead << top1 << top1_tail << limits.top1 << std::endl;
    return 1;
  }
  if (false_rate > limits.false_rate) {
    std::cerr << "blind: error: false attribution rate " << false_rate << " is above the allowed " << limits.false_rate
              << std::endl;
    return 1;
  }
  return 0;
}

// The blind check of the ensemble method: builds the ensemble once, runs and diagnoses every case.
int run_ensemble_blind(const std::vector<BlindListCase>& truth, const Inputs& in, const std::vector<double>& stresses,
                       const BlindLimits& limits) {
  const DiagnosisSetup& setup = in.setup;
  const EnsembleSettings& es = in.es;
  const std::string& out = in.out;
  dem::prepare_output_folder(out, in.overwrite);
  ProcessRunner runner(in.exe, in.baseline, in.cache, in.jobs, std::cout, in.ranks);
  runner.use_result_store(in.store, in.record);
  const EnsembleLibrary lib = build_ensemble_library(all_feature_keys(stresses, es.tilt), stresses, setup.effects,
                                                     setup.features, in.noise, es, runner, std::cout);
  std::vector<EnsembleBlindCase> cases;
  {
    std::ofstream h(out + "/hidden.csv");
    h << "case,hidden,magnitude\n";
    for (std::size_t i = 0; i < truth.size(); ++i) {
      cases.emplace_back();
      cases.back().truth = truth[i];
      std::string n, m;
      for (std::size_t k = 0; k < truth[i].effects.size(); ++k)
        n += (k ? "+" : "") + truth[i].effects[k], m += (k ? "+" : "") + number_or_dash(truth[i].magnitudes[k], 6);
      h << i + 1 << "," << (n.empty() ? "none" : n) << "," << m << "\n";
    }
  }
  const EnsembleBlindScores s = run_blind_ensemble(cases, lib, setup.effects, setup.features, es, runner, out, std::cout);
  const std::string table = ensemble_blind_markdown(cases, s);
  std::ofstream(out + "/blind.md") << "# Blind check of the ensemble diagnosis\n\nBaseline `" << in.baseline << "`, "
                                   << lib.simulations << " ensemble simulations.\n\n" << table
                                   << "\n## Detectability\n\n" << detectability_markdown(lib)
                                   << "\n## Void ratio reached\n\n" << void_ratio_markdown(lib);
  std::cout << "\n" << table << "\n" << detectability_markdown(lib) << "\nblind: " << runner.runs_started()
            << " simulations run, " << runner.runs_cached() << " taken from the cache; table in " << out << "/blind.md"
            << std::endl;
  const std::size_t scored = s.detectable + s.undetectable + s.pairs + s.none;
  if (scored < cases.size()) {
    std::cerr << "blind: error: " << cases.size() - scored << " case(s) were not diagnosed (see blind_cases.csv)" << std::endl;
    return 1;
  }
  if (limits.top1 >= 0 && s.detectable == 0) {
    std::cerr << "blind: error: no case is above detectability, so --require-top1 cannot be scored" << std::endl;
    return 1;
  }
  const double top1 = s.detectable ? double(s.detectable_right) / s.detectable : 1.0;
  const double false_rate = s.none ? double(s.false_attributions) / s.none : 0.0;
  return check_marks(top1, "detectable cases named ", ", below the required ", false_rate, limits);
}

// The blind check of the grid method: random hidden effects, one diagnosis per case.
int run_grid_blind(const BlindSettings& b, const Inputs& in, const BlindLimits& limits) {
  const std::string& out = in.out;
  dem::prepare_output_folder(out, in.overwrite);
  ProcessRunner runner(in.exe, in.baseline, in.cache, in.jobs, std::cout, in.ranks);
  runner.use_result_store(in.store, in.record);
  auto cases = draw_blind_cases(in.setup.effects, b);
  std::cout << "blind: " << cases.size() << " cases over " << in.setup.effects.size()
            << " effects; the hidden draws go to " << out << "/hidden.csv, the diagnosis reads only the lab files"
            << std::endl;
  {
    std::ofstream h(out + "/hidden.csv");
    h << "case,hidden,magnitude\n";
    for (std::size_t i = 0; i < cases.size(); ++i) h << i + 1 << "," << cases[i].hidden << "," << cases[i].magnitude << "\n";
  }
  const BlindScores s = run_blind(cases, in.setup, b, runner, out, std::cout);
  const std::string table = blind_table_markdown(cases, s);
  std::ofstream(out + "/blind.md") << "# Blind check of the diagnosis\n\nBaseline `" << in.baseline << "`, "
                                   << b.replicates << " replicates per case, noise " << in.noise.stress_kPa << " kPa / "
                                   << in.noise.vertical_mm << " mm.\n\n" << table;
  std::cout << "\n" << table << "\nblind: " << runner.runs_started() << " simulations run, " << runner.runs_cached()
            << " taken from the cache; table in " << out << "/blind.md" << std::endl;
  if (s.effect_cases + s.none_cases < cases.size()) {
    std::cerr << "blind: error: " << cases.size() - s.effect_cases - s.none_cases << " case(s) did not run" << std::endl;
    return 1;
  }
  return check_marks(s.top1(), "top-1 identification ", " is below the required ", s.false_rate(), limits);
}

// Targets of the lab table rows (peak, and phi_peak where the row has it); adds their normal
// stresses to the setup.
void add_table_targets(const std::string& where, const std::vector<std::string>& rows, const std::string& material,
                       const std::string& table, std::size_t replicates, Inputs& in) {
  DiagnosisSetup& setup = in.setup;
  const auto lab = read_lab_table(table);
  for (const auto& name : rows) {
    const LabRow* row = nullptr;
    for (const auto& x : lab)
      if (x.designation == name && x.material == material) row = &x;
    if (!row) throw InputError(where + ": Lab/table rows: no row '" + name + "' of " + material + " in " + table);
    Target t;
    t.normal_stress_kPa = row->normal_stress_kPa;
    t.feature = "peak";
    t.mean = 0.5 * (row->peak_shear_stress_min_kPa + row->peak_shear_stress_max_kPa);
    t.sd = std::max(0.5 * (row->peak_shear_stress_max_kPa - row->peak_shear_stress_min_kPa), in.noise.stress_kPa);
    t.scatter_source = "table range (half)";
    // The ensemble method takes the row's mean of its replicates; their scatter is the noise
    // model's (the range of 3 cannot estimate it).
    if (in.ensemble) t.n = replicates;
    setup.targets.push_back(t);
    if (std::find(setup.normal_stresses_kPa.begin(), setup.normal_stresses_kPa.end(), t.normal_stress_kPa) ==
        setup.normal_stresses_kPa.end())
      setup.normal_stresses_kPa.push_back(t.normal_stress_kPa);
    // phi' is the peaks' Mohr-Coulomb fit: the ensemble method observes the peaks themselves.
    if (!in.ensemble && row->phi_average_deg && row->phi_low_deg && row->phi_high_deg) {
      Target p;
      p.feature = "phi_peak";
      p.mean = *row->phi_average_deg;
      p.sd = 0.5 * (*row->phi_high_deg - *row->phi_low_deg);
      p.scatter_source = "table range (half)";
      setup.targets.push_back(p);
    }
  }
}

// The ensemble diagnosis of lab curve groups.
int run_ensemble_lab(const std::vector<LabGroup>& groups, Inputs& in) {
  DiagnosisSetup& setup = in.setup;
  EnsembleSettings& es = in.es;
  es.replicates = SIZE_MAX;
  for (const auto& g : groups) es.replicates = std::min(es.replicates, g.files.size());
  for (const auto& t : setup.targets) es.replicates = std::min(es.replicates, t.n);  // table rows
  if (es.replicates < 2)
    throw InputError(in.where + ": Lab/curves: " + std::to_string(es.replicates) +
                     " replicate(s) at one normal stress; the ensemble method needs at least 2 per stress");
  if (groups.empty()) es.components = 0;  // table rows: no curves to score
  check_ensemble_settings(es, in.where + ": Ensemble");
  dem::prepare_output_folder(in.out, in.overwrite);
  ProcessRunner runner(in.exe, in.baseline, in.cache, in.jobs, std::cout, in.ranks);
  runner.use_result_store(in.store, in.record);
  std::vector<std::string> keys;
  for (const auto& t : setup.targets) keys.push_back(t.key());
  // Whole-curve components need the vertical column.
  for (const auto& g : groups)
    if (g.curves.front().vertical_mm.empty()) es.components = 0;
  EnsembleLibrary lib =
      build_ensemble_library(keys, setup.normal_stresses_kPa, setup.effects, setup.features, in.noise, es, runner, std::cout);
  std::size_t started = 0, cached = 0, stored = 0;  // the reference model's runs
  if (!in.reference.empty()) {
    ProcessRunner reference(in.exe, in.reference, in.cache, in.jobs, std::cout, in.ranks);
    reference.use_result_store(in.reference_store.empty() ? in.store : in.reference_store, in.record);
    correct_to_reference(lib, fs::path(in.reference).filename().string(), in.reference_seeds, reference, std::cout,
                         in.reference_effect_seeds);
    started = reference.runs_started(), cached = reference.runs_cached(), stored = reference.runs_from_store();
  }
  const auto pcs = pc_targets(lib, groups);
  setup.targets.insert(setup.targets.end(), pcs.begin(), pcs.end());
  EnsembleDiagnosis d = diagnose_ensemble(lib, setup.targets, es);
  realised_pair_test(lib, setup.targets, es, d, runner, std::cout);
  const auto shrink = realise_ensemble(lib, d, setup.targets, es, runner, std::cout);
  ensemble_report(in.out, lib, d, setup.targets, in.baseline, shrink, es.discrepancy);
  std::cout << "\n" << d.decision.text << "\ndiagnose: report " << in.out << "/report.md ("
            << runner.runs_started() + started << " simulations run, " << runner.runs_cached() + cached << " cached, "
            << runner.runs_from_store() + stored << " from the result store)" << std::endl;
  return 0;
}

}  // namespace

Inputs read_inputs(dealii::ParameterHandler& prm, const std::string& file) {
  Inputs in;
  in.where = file;
  in.dir = fs::path(file).parent_path().string();
  prm.enter_subsection("Diagnosis");
  in.baseline = resolve(in.dir, prm.get("baseline"));
  const std::string library = resolve(in.dir, prm.get("effect library"));
  const auto names = split(prm.get("effects"), ',');
  in.setup.grid_points = prm.get_integer("grid points");
  in.setup.seed = prm.get_integer("seed");
  in.jobs = prm.get_integer("jobs");
  in.ranks = prm.get_integer("ranks per simulation");
  in.cache = resolve(in.dir, prm.get("cache folder"));
  in.store = resolve(in.dir, prm.get("result store"));
  in.record = prm.get_bool("record results");
  if (in.record && in.store.empty())
    throw InputError(file + ": Diagnosis/record results = true needs Diagnosis/result store, the file to record into");
  if (!in.store.empty() && !in.record && !fs::exists(in.store))
    throw InputError(file + ": Diagnosis/result store = '" + in.store + "': no such file");
  in.setup.realise = prm.get_bool("realise");
  in.exe = prm.get("executable");
  in.ensemble = prm.get("method") == "ensemble";
  prm.leave_subsection();
  EnsembleSettings& es = in.es;
  prm.enter_subsection("Ensemble");
  es.noise_seeds = prm.get_integer("noise seeds");
  es.heldout_seeds = prm.get_integer("held-out seeds");
  es.seeds = prm.get_integer("seeds");
  es.magnitudes = prm.get_integer("magnitudes");
  es.first_seed = prm.get_integer("first seed");
  es.false_rate = prm.get_double("false attribution rate");
  es.components = prm.get_integer("principal components");
  es.realise_seeds = prm.get_integer("realise seeds");
  es.tilt = prm.get_bool("cap tilt");
  es.seed_blocks = prm.get_bool("seed blocks");
  if (const std::string t = prm.get("pair threshold"); t == "realised") {
    es.pair_test_realised = true;
  } else if (t != "none") {
    double v = -1;
    if (!csv::parse_double(t, v) || !(v >= 0))
      throw InputError(file + ": Ensemble/pair threshold = '" + t + "': give a number >= 0, realised or none");
    es.pair_threshold = v;
  }
  es.discrepancy = parse_discrepancy(prm.get("discrepancy"), file + ": Ensemble/discrepancy");
  in.reference = resolve(in.dir, prm.get("reference baseline"));
  in.reference_seeds = static_cast<std::size_t>(prm.get_integer("reference seeds"));
  in.reference_effect_seeds = static_cast<std::size_t>(prm.get_integer("reference effect seeds"));
  in.reference_store = resolve(in.dir, prm.get("reference result store"));
  if (!in.reference_store.empty() && !in.record && !fs::exists(in.reference_store))
    throw InputError(file + ": Ensemble/reference result store = '" + in.reference_store + "': no such file");
  if (!in.reference.empty() && !fs::exists(in.reference))
    throw InputError(file + ": Ensemble/reference baseline = '" + in.reference + "': no such file");
  if (in.reference_effect_seeds > 0 && in.reference.empty())
    throw InputError(file + ": Ensemble/reference effect seeds = " + std::to_string(in.reference_effect_seeds) +
                     ": no Ensemble/reference baseline is given (the effect runs are the reference model's)");
  if (in.reference_effect_seeds == 1 || in.reference_effect_seeds > in.reference_seeds)
    throw InputError(file + ": Ensemble/reference effect seeds = " + std::to_string(in.reference_effect_seeds) +
                     ": must be 0 or 2 to Ensemble/reference seeds (" + std::to_string(in.reference_seeds) +
                     "): the effect runs pair with the reference baseline's seeds");
  if (es.pair_test_realised && in.reference_effect_seeds > 0)
    throw InputError(file + ": Ensemble/pair threshold = realised with Ensemble/reference effect seeds = " +
                     std::to_string(in.reference_effect_seeds) +
                     ": the test runs the library's model, the scaled emulators stand for the reference's; use one of them");
  prm.leave_subsection();
  if (in.baseline.empty()) throw InputError(file + ": Diagnosis/baseline is empty; give the baseline direct_shear .prm");
  if (!fs::exists(in.baseline)) throw InputError(file + ": Diagnosis/baseline = '" + in.baseline + "': no such file");
  if (in.exe.empty()) in.exe = direct_shear_executable();
  in.setup.effects = select_effects(read_effect_library(library), names, file + ": Diagnosis/effects");
  // The grid method has no seed ensemble to measure the void ratio a control reaches: its grid
  // spans the control's prior, and it says so.
  if (!in.ensemble)
    for (const Effect& e : in.setup.effects)
      if (e.void_ratio_prior)
        std::cout << "diagnose: " << e.name << ": 'prior void ratio' (" << library
                  << ") is read by the ensemble method only; the grid spans the control's prior, " << e.parameter
                  << " " << e.format(e.prior_low) << " - " << e.format(e.prior_high) << std::endl;
  FeatureSettings& f = in.setup.features;
  prm.enter_subsection("Features");
  f.stiffness_window_mm = prm.get_double("stiffness window");
  f.residual_window_mm = prm.get_double("residual window");
  f.dilation_window_mm = prm.get_double("dilation window");
  f.smoothing_mm = prm.get_double("smoothing");
  prm.leave_subsection();
  MeasurementNoise& noise = in.noise;
  prm.enter_subsection("Noise");
  noise.stress_kPa = prm.get_double("stress");
  noise.vertical_mm = prm.get_double("vertical");
  noise.horizontal_mm = prm.get_double("horizontal");
  noise.tilt_rad = prm.get_double("tilt");
  noise.min_replicates = prm.get_integer("min replicates");
  prm.leave_subsection();
  prm.enter_subsection("Output");
  in.out = resolve(fs::current_path().string(), prm.get("folder"));
  in.overwrite = prm.get_bool("overwrite");
  prm.leave_subsection();
  if (in.cache.empty()) in.cache = (fs::path(in.out).parent_path() / "diagnose_cache").string();
  return in;
}

int run_blind(dealii::ParameterHandler& prm, Inputs& in, const BlindLimits& limits) {
  BlindSettings b;
  prm.enter_subsection("Blind");
  b.cases = prm.get_integer("cases");
  b.replicates = prm.get_integer("replicates");
  b.first_replicate_seed = prm.get_integer("first replicate seed");
  b.rng_seed = prm.get_integer("rng seed");
  b.normal_stress_kPa = prm.get_double("normal stress");
  const std::string stress_text = prm.get("normal stresses");
  const std::string list = resolve(in.dir, prm.get("case list"));
  prm.leave_subsection();
  b.noise = in.noise;
  if (!in.ensemble) {
    for (const auto& [entry, value] : {std::pair{"normal stresses", stress_text}, std::pair{"case list", list}})
      if (!value.empty())
        throw InputError(in.where + ": Blind/" + entry + " = '" + value +
                         "' is read by the ensemble method only (Diagnosis/method = ensemble); the grid method's blind "
                         "cases are at Blind/normal stress, drawn at random");
    return run_grid_blind(b, in, limits);
  }
  std::vector<double> stresses = stress_list(stress_text, in.where + ": Blind/normal stresses", true);
  if (stresses.empty()) stresses.push_back(b.normal_stress_kPa);
  const std::vector<BlindListCase> truth =
      list.empty() ? draw_blind_list(in.setup.effects, b.cases, b.replicates, b.first_replicate_seed, b.rng_seed, stresses, in.noise)
                   : read_blind_case_list(list, in.setup.effects, stresses);
  in.es.replicates = SIZE_MAX;
  for (const auto& c : truth) in.es.replicates = std::min(in.es.replicates, c.replicate_seeds.size());
  check_ensemble_settings(in.es, in.where + ": Ensemble");
  return run_ensemble_blind(truth, in, stresses, limits);
}

int check_preparation(dealii::ParameterHandler& prm, Inputs& in) {
  prm.enter_subsection("Blind");
  const double stress = prm.get_double("normal stress");
  prm.leave_subsection();
  RunSpec base;
  base.seed = in.setup.seed;
  base.normal_stress_kPa = stress;
  std::vector<RunSpec> specs{base};
  std::vector<const Effect*> checked;
  for (const Effect& e : in.setup.effects) {
    if (!e.preparation) continue;
    if (!e.baseline_value) {
      std::cout << "preparation check: " << e.name << ": the library declares no baseline value; not checked" << std::endl;
      continue;
    }
    RunSpec r = base;
    r.settings = e.settings;
    r.settings.emplace_back(e.parameter, dem::format_number(*e.baseline_value, 9));
    r.own_preparation = true;
    specs.push_back(r);
    checked.push_back(&e);
  }
  if (checked.empty())
    throw InputError(in.where + ": Diagnosis/effects: no preparation-stage effect with a baseline value to check");
  ProcessRunner runner(in.exe, in.baseline, in.cache, in.jobs, std::cout, in.ranks);
  runner.use_result_store(in.store, in.record);
  const auto curves = runner.run(specs);
  std::vector<std::size_t> job_of;
  const auto jobs = runner.plan(specs, job_of);
  auto bytes = [](const std::string& f) {
    std::ifstream i(f, std::ios::binary);
    std::ostringstream o;
    o << i.rdbuf();
    return o.str();
  };
  const std::string ref_file = runner.folder_of(jobs[job_of[0]]) + "/shear.csv";
  if (!curves[0]) throw InputError("preparation check: the baseline run failed (" + runner.folder_of(jobs[job_of[0]]) + ".log)");
  const std::string ref = bytes(ref_file);
  int status = 0;
  for (std::size_t k = 0; k < checked.size(); ++k) {
    const std::string f = runner.folder_of(jobs[job_of[k + 1]]) + "/shear.csv";
    const bool same = curves[k + 1] && bytes(f) == ref;
    std::cout << "preparation check: " << checked[k]->name << " at its baseline value "
              << checked[k]->format(*checked[k]->baseline_value) << ", seed " << base.seed << ", " << stress << " kPa: "
              << (same ? "shear.csv equals the baseline's byte for byte" : "shear.csv differs from the baseline's") << " ("
              << f << " against " << ref_file << ")" << std::endl;
    if (!same) status = 1;
  }
  return status;
}

int run_lab(dealii::ParameterHandler& prm, Inputs& in) {
  const std::string& where = in.where;
  DiagnosisSetup& setup = in.setup;
  prm.enter_subsection("Lab");
  std::vector<std::string> curves;
  for (const auto& c : split(prm.get("curves"), ',')) curves.push_back(resolve(in.dir, c));
  const std::vector<double> declared = stress_list(prm.get("normal stresses"), where + ": Lab/normal stresses", false);
  const auto rows = split(prm.get("table rows"), ',');
  const std::string material = prm.get("table material");
  const std::size_t table_replicates = static_cast<std::size_t>(prm.get_integer("table replicates"));
  std::string table = resolve(in.dir, prm.get("table"));
  std::vector<DirectionalFinding> findings;
  for (const auto& f : split(prm.get("findings"), ';')) {
    const auto parts = split(f, ':');
    const auto& known = curve_feature_names();
    if (parts.size() != 3 || (parts[1] != "+" && parts[1] != "-") ||
        std::find(known.begin(), known.end(), parts[0]) == known.end())
      throw InputError(where + ": Lab/findings: '" + f + "' is not 'feature:+|-:text' with a known feature");
    findings.push_back({parts[0], parts[1] == "+" ? +1 : -1, parts[2]});
  }
  prm.leave_subsection();
  if (curves.empty() && rows.empty()) throw InputError(where + ": give Lab/curves or Lab/table rows");
  if (in.ensemble && !rows.empty() && !curves.empty())
    throw InputError(where + ": Lab/table rows and Lab/curves: the ensemble method takes one or the other");
  std::vector<LabGroup> groups;
  if (!curves.empty()) {
    groups = read_lab_groups(curves, declared);
    setup.targets = targets_from_curves(groups, setup.features, in.noise);
    for (const auto& g : groups) setup.normal_stresses_kPa.push_back(g.normal_stress_kPa);
  }
  if (!rows.empty()) {
    if (table.empty()) table = dem::resource_path("data/lab_tables.csv");
    add_table_targets(where, rows, material, table, table_replicates, in);
  }
  if (in.ensemble) return run_ensemble_lab(groups, in);
  dem::prepare_output_folder(in.out, in.overwrite);
  std::cout << "diagnose: " << setup.targets.size() << " lab targets at " << setup.normal_stresses_kPa.size()
            << " normal stress(es); " << setup.effects.size() << " effects; cache " << in.cache << std::endl;
  ProcessRunner runner(in.exe, in.baseline, in.cache, in.jobs, std::cout, in.ranks);
  runner.use_result_store(in.store, in.record);
  const DiagnosisOutcome o = run_diagnosis(setup, runner, std::cout);
  report(in.out, o, groups, findings, in.noise, setup.features, in.baseline, setup.effects);
  plot(in.out);
  std::cout << "\n" << o.diagnosis.verdict << "\n";
  for (const auto& e : o.diagnosis.explanation) std::cout << "  - " << e << "\n";
  std::cout << "diagnose: report " << in.out << "/report.md (" << runner.runs_started() << " simulations run, "
            << runner.runs_cached() << " cached, " << runner.runs_from_store() << " from the result store)" << std::endl;
  return 0;
}

}  // namespace diagnose
