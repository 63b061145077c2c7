// diagnose: where a simulated direct shear test departs from lab data, which unmodelled
// effect explains it, and how far the gap shrinks once that effect is added; with --blind,
// the check of the diagnosis itself on synthetic lab data with a hidden effect.
// The logic lives in analysis/diagnosis*.h; this file parses parameters, runs and reports.
#include <deal.II/base/parameter_handler.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "analysis/diagnosis.h"
#include "analysis/diagnosis_run.h"
#include "analysis/lab_data.h"
#include "dem/errors.h"
#include "io/output.h"
#include "io/parameters.h"

namespace {
namespace P = dealii::Patterns;
namespace fs = std::filesystem;
using namespace analysis;

void declare(dealii::ParameterHandler& prm) {
  prm.enter_subsection("Diagnosis");
  prm.declare_entry("baseline", "", P::Anything(), "Baseline direct_shear .prm (relative to this file).");
  prm.declare_entry("effect library", "effects.lib", P::Anything(), "Effect library (relative to this file; format in docs/diagnosis.md).");
  prm.declare_entry("effects", "", P::Anything(), "Comma-separated effect names to try (empty: all of the library).");
  prm.declare_entry("grid points", "4", P::Integer(2, 50), "Magnitudes per effect, evenly spaced on its prior scale.");
  prm.declare_entry("seed", "1", P::Integer(0), "Particles/seed of the diagnosis's specimen.");
  prm.declare_entry("jobs", "2", P::Integer(1, 256), "Simulations run at the same time.");
  prm.declare_entry("cache folder", "", P::Anything(), "Cache of simulation runs (empty: <output folder>/../diagnose_cache).");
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
  prm.declare_entry("cap tilt", "false", P::Bool(), "Blind cases: the synthetic lab records the cap tilt (cap_tilt_rad) and the tilt features are observables.");
  prm.leave_subsection();
  prm.enter_subsection("Lab");
  prm.declare_entry("curves", "", P::Anything(), "Comma-separated lab curve CSV files, one per replicate (relative to this file).");
  prm.declare_entry("normal stresses", "50", P::Anything(), "Normal stress (kPa) of all curves, or one per curve.");
  prm.declare_entry("table rows", "", P::Anything(), "Table-only lab data: comma-separated designations of data/lab_tables.csv (e.g. N-50-D).");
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

std::string f3(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

void write_curve(const std::string& path, const ShearCurve& c) {
  std::ofstream o(path);
  o << "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n";
  for (std::size_t i = 0; i < c.displacement_mm.size(); ++i)
    o << c.displacement_mm[i] << "," << c.shear_stress_kPa[i] << ","
      << (c.vertical_mm.empty() ? 0.0 : c.vertical_mm[i]) << "\n";
}

void plot(const std::string& folder) {
  const std::string script = std::string(GB_SOURCE_DIR) + "/scripts/plot_diagnosis.py";
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + folder + "' > '" + folder + "/plot.log' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::cerr << "diagnose: warning: the plots were not made (needs /usr/bin/python3 with matplotlib; see "
              << folder << "/plot.log)" << std::endl;
}

// Markdown report of a diagnosis with the inputs it had.
void report(const std::string& folder, const DiagnosisOutcome& o, const std::vector<LabGroup>& groups,
            const std::vector<DirectionalFinding>& findings, const MeasurementNoise& noise,
            const FeatureSettings& fs_, const std::string& baseline, const std::vector<Effect>& effects) {
  const Diagnosis& d = o.diagnosis;
  std::ofstream manifest(folder + "/plot_manifest.csv");
  manifest << "kind,normal_stress_kPa,path\n";
  for (const auto& g : groups)
    for (const auto& f : g.files) manifest << "lab," << g.normal_stress_kPa << "," << fs::absolute(f).string() << "\n";
  for (const auto& [s, c] : o.baseline_curves) {
    const std::string p = folder + "/baseline_" + f3(s, 4) + "kPa.csv";
    write_curve(p, c);
    manifest << "baseline," << s << "," << p << "\n";
  }
  for (const auto& [s, c] : o.best_curves) {
    const std::string p = folder + "/best_" + f3(s, 4) + "kPa.csv";
    write_curve(p, c);
    manifest << "best:" << d.best << "," << s << "," << p << "\n";
  }
  const Calibration* top = d.best != "none" && !d.ranking.empty() ? &d.ranking.front() : nullptr;
  {
    std::ofstream g(folder + "/gaps.csv");
    g << "target,z_before,z_after_predicted,z_after_realised\n";
    for (std::size_t t = 0; t < d.targets.size(); ++t)
      g << '"' << d.targets[t].key() << "\"," << d.before.z[t] << "," << (top ? top->after.z[t] : NAN) << ","
        << (o.realised ? o.realised->z[t] : NAN) << "\n";
  }
  std::ofstream r(folder + "/report.md");
  r << "# Sim-to-real gap diagnosis\n\nBaseline: `" << baseline << "`. ";
  if (groups.empty()) r << "Lab data: table rows only (no curves).\n\n";
  for (const auto& g : groups) {
    r << "Lab curves at " << g.normal_stress_kPa << " kPa: " << g.files.size() << " replicate(s)";
    if (g.files.size() < noise.min_replicates) r << " (fewer than " << noise.min_replicates << ": the scatter is the stated noise)";
    r << ".\n";
  }
  r << "\nStated measurement noise: load cell " << noise.stress_kPa << " kPa, vertical transducer " << noise.vertical_mm
    << " mm. Feature windows: stiffness " << fs_.stiffness_window_mm << " mm, residual " << fs_.residual_window_mm
    << " mm, dilation " << fs_.dilation_window_mm << " mm, smoothing " << fs_.smoothing_mm << " mm.\n\n";
  std::vector<std::string> missing;
  for (const auto& f : curve_feature_names()) {
    bool have = false;
    for (const auto& t : d.targets) have = have || t.feature == f;
    if (!have) missing.push_back(f);
  }
  if (!missing.empty()) {
    r << "Features the lab data lacks (not used): ";
    for (std::size_t k = 0; k < missing.size(); ++k) r << (k ? ", " : "") << missing[k];
    r << ".\n\n";
  }
  r << "## Verdict\n\n" << d.verdict << "\n\n";
  for (const auto& e : d.explanation) r << "- " << e << "\n";
  r << "\n## Where the gap lies\n\nGaps are (simulation - lab mean) / lab scatter. Overall discrepancy (root mean "
       "square of the gaps): "
    << f3(d.before.overall) << " sd before";
  if (top) r << ", " << f3(top->after.overall) << " sd predicted with " << top->effect;
  if (o.realised) r << ", " << f3(o.realised->overall) << " sd realised (re-run)";
  r << ".\n\n| target | lab mean | lab sd | n | scatter from | baseline | gap before (sd) | gap after, predicted | gap after, realised |\n"
       "|---|---|---|---|---|---|---|---|---|\n";
  std::vector<std::size_t> order(d.targets.size());
  for (std::size_t t = 0; t < order.size(); ++t) order[t] = t;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double za = std::isfinite(d.before.z[a]) ? std::abs(d.before.z[a]) : -1;
    const double zb = std::isfinite(d.before.z[b]) ? std::abs(d.before.z[b]) : -1;
    return za > zb;
  });
  for (std::size_t t : order) {
    const Target& tg = d.targets[t];
    const auto it = d.baseline.find(tg.key());
    r << "| " << tg.key() << " (" << feature_unit(tg.feature) << ") | " << f3(tg.mean, 4) << " | " << f3(tg.sd, 3)
      << " | " << tg.n << " | " << tg.scatter_source << " | " << (it != d.baseline.end() ? f3(it->second, 4) : "-")
      << " | " << f3(d.before.z[t], 3) << " | " << (top ? f3(top->after.z[t], 3) : "-") << " | "
      << (o.realised ? f3(o.realised->z[t], 3) : "-") << " |\n";
  }
  for (const auto& g : groups)
    for (const auto& [s, c] : o.baseline_curves)
      if (s == g.normal_stress_kPa) {
        const auto ex = band_exits(g, c, noise, 2.0, fs_.smoothing_mm);
        r << "\nPointwise, at " << s << " kPa, the baseline leaves the lab band (mean +- 2 sd): ";
        if (ex.empty()) r << "nowhere.";
        for (std::size_t k = 0; k < ex.size(); ++k)
          r << (k ? "; " : "") << ex[k].quantity << " from " << f3(ex[k].from_mm) << " to " << f3(ex[k].to_mm)
            << " mm (up to " << f3(ex[k].worst_z, 2) << " sd)";
        r << "\n";
      }
  r << "\n## Which effect\n\nEach effect added to the baseline and calibrated within its prior. Relative likelihood: "
       "Akaike-type weights with a Bonferroni penalty per calibrated parameter (docs/diagnosis.md). "
    << "No effect: " << f3(d.none_weight, 2) << ".\n\n"
    << "| rank | effect | calibrated | interval (chi2 + 1) | gap after (sd) | gap closed | relative likelihood | note |\n"
       "|---|---|---|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < d.ranking.size(); ++k) {
    const auto& c = d.ranking[k];
    const Effect* e = nullptr;
    for (const auto& x : effects)
      if (x.name == c.effect) e = &x;
    r << "| " << k + 1 << " | " << c.effect << " | " << (e ? e->format(c.magnitude) : f3(c.magnitude)) << " | "
      << (e ? e->format(c.low) : f3(c.low)) << " - " << (e ? e->format(c.high) : f3(c.high)) << " | "
      << f3(c.after.overall) << " | " << f3(100 * c.closed_fraction, 3) << " % | " << f3(c.weight, 2) << " | "
      << (c.flat ? "features hardly move over the prior" : (c.at_prior_edge ? "at the prior edge" : "")) << " |\n";
  }
  if (!findings.empty()) {
    r << "\n## Qualitative findings\n\nFor each effect: whether some magnitude in its prior moves the feature from the "
         "baseline in the direction of the finding (by more than the stated noise).\n\n| effect |";
    for (const auto& f : findings) r << " " << f.text << " |";
    r << " reproduced |\n|---|";
    for (std::size_t k = 0; k <= findings.size(); ++k) r << "---|";
    r << "\n";
    for (const auto& scan : o.scans) {
      r << "| " << scan.effect->name << " |";
      int yes = 0;
      for (const auto& f : findings) {
        double best = -1e300;
        for (const auto& [key, v0] : d.baseline)
          if (key.rfind(f.feature + " @", 0) == 0)
            for (const auto& m : scan.features) {
              const auto it = m.find(key);
              if (it != m.end() && std::isfinite(it->second)) best = std::max(best, f.sign * (it->second - v0));
            }
        const double tol = f.feature == "max_dilation_rate" ? noise.vertical_mm / fs_.dilation_window_mm
                           : (is_vertical_feature(f.feature) ? noise.vertical_mm : noise.stress_kPa);
        const bool ok = best > tol;
        yes += ok;
        r << " " << (best > -1e299 ? (ok ? "yes" : "no") + std::string(" (") + f3(best, 2) + ")" : "-") << " |";
      }
      r << " " << yes << " / " << findings.size() << " |\n";
    }
  }
  r << "\n## Plots\n\n![curves](curves.png)\n\n![gaps](gaps.png)\n";
}

// Exit status of bad input (docs/user_guide.md, "Errors").
constexpr int kBadInput = 2;

std::string unit_magnitude(const Effect& e, double u) { return e.format(e.from_unit(u)); }

// Markdown report of an ensemble diagnosis.
void ensemble_report(const std::string& folder, const EnsembleLibrary& lib, const EnsembleDiagnosis& d,
                     const std::vector<Target>& targets, const std::string& baseline,
                     const std::optional<ShrinkEstimate>& shrink) {
  const Decision& dc = d.decision;
  std::ofstream r(folder + "/report.md");
  r << "# Sim-to-real gap diagnosis (ensemble method)\n\nBaseline: `" << baseline << "`; " << lib.simulations
    << " simulations: " << lib.noise.ensemble << " noise seeds and " << lib.heldout.rows()
    << " held-out seeds of the baseline, " << lib.seeds << " seeds per design point. Lab: " << d.replicates
    << " replicates per normal stress.\n\n"
    << "## Verdict\n\n" << answer_name(dc.answer) << ": " << dc.text << "\n\n"
    << "Statistic T (log Bayes factor of the best effect against none): " << f3(dc.statistic)
    << "; threshold from the held-out seeds: " << f3(d.threshold) << ". Baseline implausibility: "
    << f3(dc.baseline_implausibility) << " (cutoff " << kImplausibilityCutoff << "). Noise model shrinkage: "
    << f3(lib.noise.shrinkage, 2) << ".\n\n"
    << "## Effects\n\n| effect | log evidence - log evidence(none) | min implausibility | ruled out | magnitude (mode) | 90 % interval |\n"
       "|---|---|---|---|---|---|\n";
  for (const auto& f : dc.fits) {
    const Effect* e = nullptr;
    for (const Effect* x : lib.effects)
      if (x->name == f.effect) e = x;
    r << "| " << f.effect << " | " << f3(f.log_evidence - dc.log_evidence_none) << " | " << f3(f.min_implausibility)
      << " | " << (f.min_implausibility > kImplausibilityCutoff ? "yes" : "no") << " | " << unit_magnitude(*e, f.u_map)
      << " | " << unit_magnitude(*e, f.u_low) << " - " << unit_magnitude(*e, f.u_high) << " |\n";
  }
  r << "\n## Observables\n\n| observable | lab mean | baseline ensemble mean | replicate sd (noise model) | gap (replicate sd) |\n"
       "|---|---|---|---|---|\n";
  for (std::size_t t = 0; t < targets.size(); ++t) {
    const auto it = std::find(lib.keys.begin(), lib.keys.end(), targets[t].key());
    const auto k = static_cast<Eigen::Index>(it - lib.keys.begin());
    const double sd = std::sqrt(lib.noise.covariance(k, k));
    r << "| " << targets[t].key() << " (" << feature_unit(targets[t].feature) << ") | " << f3(targets[t].mean, 4) << " | "
      << f3(lib.noise.mean(k), 4) << " | " << f3(sd) << " | " << f3((targets[t].mean - lib.noise.mean(k)) / sd) << " |\n";
  }
  r << "\nObservables: the curve features; the cap-tilt features (rad, positive when the cap's edge toward which the "
       "lower box moves goes down) where the lab gives " << kTiltColumn << "; pc1, pc2, ...: whitened principal-component "
       "scores of the stress and vertical curves resampled on " << kCurveGridPoints << " points";
  for (std::size_t j = 0; j < lib.span_mm.size(); ++j)
    r << (j ? "," : " up to") << " " << f3(lib.span_mm[j]) << " mm at " << f3(lib.normal_stresses_kPa[j], 4) << " kPa ("
      << f3(100 * lib.bases[j].explained, 3) << " % of the seed ensemble's variance)";
  r << (lib.bases.empty() ? " (none used)" : "") << ".\n\n## How far the gap shrinks\n\n";
  if (shrink)
    r << "Overall gap (root mean square over the observables, replicate sd): " << f3(shrink->before)
      << " before; predicted shrink " << f3(shrink->predicted) << " +- " << f3(shrink->predicted_se)
      << " (emulator); realised shrink " << f3(shrink->realised) << " +- " << f3(shrink->realised_se) << " (" << shrink->seeds
      << " seeds re-run with " << dc.set.front() << " at its mode, paired with the same baseline seeds; jackknife standard "
      "error).\n";
  else
    r << "Not realised (no attribution, or Ensemble/realise seeds = 0).\n";
  r << "\n## Detectability at this specimen size\n\n" << detectability_markdown(lib);
}

// The blind check of the ensemble method: builds the ensemble once, runs and diagnoses every case.
int run_ensemble_blind(const std::vector<BlindListCase>& truth, const DiagnosisSetup& setup, const EnsembleSettings& es,
                       const std::vector<double>& stresses, const MeasurementNoise& noise, const std::string& exe,
                       const std::string& baseline, const std::string& cache, int jobs, const std::string& out,
                       bool overwrite, double require_top1, double require_false) {
  dem::prepare_output_folder(out, overwrite);
  ProcessRunner runner(exe, baseline, cache, jobs, std::cout);
  const EnsembleLibrary lib =
      build_ensemble_library(all_feature_keys(stresses, es.tilt), stresses, setup.effects, setup.features, noise, es, runner, std::cout);
  std::vector<EnsembleBlindCase> cases;
  {
    std::ofstream h(out + "/hidden.csv");
    h << "case,hidden,magnitude\n";
    for (std::size_t i = 0; i < truth.size(); ++i) {
      cases.emplace_back();
      cases.back().truth = truth[i];
      std::string n, m;
      for (std::size_t k = 0; k < truth[i].effects.size(); ++k)
        n += (k ? "+" : "") + truth[i].effects[k], m += (k ? "+" : "") + f3(truth[i].magnitudes[k], 6);
      h << i + 1 << "," << (n.empty() ? "none" : n) << "," << m << "\n";
    }
  }
  const EnsembleBlindScores s = run_blind_ensemble(cases, lib, setup.effects, setup.features, es, runner, out, std::cout);
  const std::string table = ensemble_blind_markdown(cases, s);
  std::ofstream(out + "/blind.md") << "# Blind check of the ensemble diagnosis\n\nBaseline `" << baseline << "`, "
                                   << lib.simulations << " ensemble simulations.\n\n" << table
                                   << "\n## Detectability\n\n" << detectability_markdown(lib);
  std::cout << "\n" << table << "\n" << detectability_markdown(lib) << "\nblind: " << runner.runs_started()
            << " simulations run, " << runner.runs_cached() << " taken from the cache; table in " << out << "/blind.md"
            << std::endl;
  const double top1 = s.detectable ? double(s.detectable_right) / s.detectable : 1.0;
  const double false_rate = s.none ? double(s.false_attributions) / s.none : 0.0;
  if (require_top1 >= 0 && top1 < require_top1) {
    std::cerr << "blind: error: detectable cases named " << top1 << ", below the required " << require_top1 << std::endl;
    return 1;
  }
  if (false_rate > require_false) {
    std::cerr << "blind: error: false attribution rate " << false_rate << " is above the allowed " << require_false << std::endl;
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  dealii::ParameterHandler prm;
  declare(prm);
  std::string file;
  bool blind = false;
  double require_top1 = -1, require_false = 2;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--print-parameters") {
      dem::print_parameter_reference(prm, std::cout);
      return 0;
    } else if (arg == "--help" || arg == "-h") {
      std::cout << "usage: diagnose file.prm [--blind [--require-top1 F] [--require-false-rate F]] | --print-parameters\n";
      return 0;
    } else if (arg == "--blind") {
      blind = true;
    } else if ((arg == "--require-top1" || arg == "--require-false-rate") && a + 1 < argc) {
      (arg == "--require-top1" ? require_top1 : require_false) = std::atof(argv[++a]);
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "diagnose: error: unknown option '" << arg << "'\n";
      return 2;
    } else {
      file = arg;
    }
  }
  if (file.empty()) {
    std::cerr << "diagnose: error: give a parameter file (see scenarios/diagnose/*.prm)\n";
    return 2;
  }
  try {
    dem::read_parameter_file(prm, file);
    const std::string dir = fs::path(file).parent_path().string();
    const std::string where = file;
    prm.enter_subsection("Diagnosis");
    const std::string baseline = resolve(dir, prm.get("baseline"));
    const std::string library = resolve(dir, prm.get("effect library"));
    const auto names = split(prm.get("effects"), ',');
    DiagnosisSetup setup;
    setup.grid_points = prm.get_integer("grid points");
    setup.seed = prm.get_integer("seed");
    const int jobs = prm.get_integer("jobs");
    std::string cache = resolve(dir, prm.get("cache folder"));
    setup.realise = prm.get_bool("realise");
    std::string exe = prm.get("executable");
    const bool ensemble = prm.get("method") == "ensemble";
    prm.leave_subsection();
    EnsembleSettings es;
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
    prm.leave_subsection();
    if (baseline.empty()) throw InputError(where + ": Diagnosis/baseline is empty; give the baseline direct_shear .prm");
    if (!fs::exists(baseline)) throw InputError(where + ": Diagnosis/baseline = '" + baseline + "': no such file");
    if (exe.empty()) exe = GB_DIRECT_SHEAR_EXE;
    setup.effects = select_effects(read_effect_library(library), names, where + ": Diagnosis/effects");
    prm.enter_subsection("Features");
    setup.features.stiffness_window_mm = prm.get_double("stiffness window");
    setup.features.residual_window_mm = prm.get_double("residual window");
    setup.features.dilation_window_mm = prm.get_double("dilation window");
    setup.features.smoothing_mm = prm.get_double("smoothing");
    prm.leave_subsection();
    MeasurementNoise noise;
    prm.enter_subsection("Noise");
    noise.stress_kPa = prm.get_double("stress");
    noise.vertical_mm = prm.get_double("vertical");
    noise.horizontal_mm = prm.get_double("horizontal");
    noise.tilt_rad = prm.get_double("tilt");
    noise.min_replicates = prm.get_integer("min replicates");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    const std::string out = resolve(fs::current_path().string(), prm.get("folder"));
    const bool overwrite = prm.get_bool("overwrite");
    prm.leave_subsection();
    if (cache.empty()) cache = (fs::path(out).parent_path() / "diagnose_cache").string();

    if (blind) {
      BlindSettings b;
      prm.enter_subsection("Blind");
      b.cases = prm.get_integer("cases");
      b.replicates = prm.get_integer("replicates");
      b.first_replicate_seed = prm.get_integer("first replicate seed");
      b.rng_seed = prm.get_integer("rng seed");
      b.normal_stress_kPa = prm.get_double("normal stress");
      prm.leave_subsection();
      b.noise = noise;
      if (ensemble) {
        prm.enter_subsection("Blind");
        std::vector<double> stresses;
        for (const auto& x : split(prm.get("normal stresses"), ',')) {
          double v;
          if (!(std::istringstream(x) >> v) || !(v > 0))
            throw InputError(where + ": Blind/normal stresses: '" + x + "' is not a positive number (kPa)");
          stresses.push_back(v);
        }
        if (stresses.empty()) stresses.push_back(b.normal_stress_kPa);
        const std::string list = resolve(dir, prm.get("case list"));
        prm.leave_subsection();
        std::vector<BlindListCase> truth =
            list.empty() ? draw_blind_list(setup.effects, b.cases, b.replicates, b.first_replicate_seed, b.rng_seed, stresses, noise)
                         : read_blind_case_list(list, setup.effects, stresses);
        es.replicates = SIZE_MAX;
        for (const auto& c : truth) es.replicates = std::min(es.replicates, c.replicate_seeds.size());
        check_ensemble_settings(es, where + ": Ensemble");
        return run_ensemble_blind(truth, setup, es, stresses, noise, exe, baseline, cache, jobs, out, overwrite, require_top1,
                                  require_false);
      }
      dem::prepare_output_folder(out, overwrite);
      ProcessRunner runner(exe, baseline, cache, jobs, std::cout);
      auto cases = draw_blind_cases(setup.effects, b);
      std::cout << "blind: " << cases.size() << " cases over " << setup.effects.size()
                << " effects; the hidden draws go to " << out << "/hidden.csv, the diagnosis reads only the lab files"
                << std::endl;
      {
        std::ofstream h(out + "/hidden.csv");
        h << "case,hidden,magnitude\n";
        for (std::size_t i = 0; i < cases.size(); ++i) h << i + 1 << "," << cases[i].hidden << "," << cases[i].magnitude << "\n";
      }
      const BlindScores s = run_blind(cases, setup, b, runner, out, std::cout);
      const std::string table = blind_table_markdown(cases, s);
      std::ofstream(out + "/blind.md") << "# Blind check of the diagnosis\n\nBaseline `" << baseline << "`, "
                                       << b.replicates << " replicates per case, noise " << noise.stress_kPa
                                       << " kPa / " << noise.vertical_mm << " mm.\n\n" << table;
      std::cout << "\n" << table << "\nblind: " << runner.runs_started() << " simulations run, " << runner.runs_cached()
                << " taken from the cache; table in " << out << "/blind.md" << std::endl;
      if (s.effect_cases + s.none_cases < cases.size()) {
        std::cerr << "blind: error: " << cases.size() - s.effect_cases - s.none_cases << " case(s) did not run" << std::endl;
        return 1;
      }
      if (require_top1 >= 0 && s.top1() < require_top1) {
        std::cerr << "blind: error: top-1 identification " << s.top1() << " is below the required " << require_top1 << std::endl;
        return 1;
      }
      if (s.false_rate() > require_false) {
        std::cerr << "blind: error: false attribution rate " << s.false_rate() << " is above the allowed " << require_false << std::endl;
        return 1;
      }
      return 0;
    }

    // Lab data: curves and/or table rows.
    prm.enter_subsection("Lab");
    std::vector<std::string> curves;
    for (const auto& c : split(prm.get("curves"), ',')) curves.push_back(resolve(dir, c));
    std::vector<double> declared;
    for (const auto& s : split(prm.get("normal stresses"), ',')) {
      double v;
      if (!(std::istringstream(s) >> v)) throw InputError(where + ": Lab/normal stresses: '" + s + "' is not a number");
      declared.push_back(v);
    }
    const auto rows = split(prm.get("table rows"), ',');
    const std::string material = prm.get("table material");
    std::string table = resolve(dir, prm.get("table"));
    if (table.empty()) table = std::string(GB_SOURCE_DIR) + "/data/lab_tables.csv";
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
    if (ensemble && !rows.empty())
      throw InputError(where + ": Lab/table rows: the ensemble method needs replicate curves (use method = grid for table rows)");
    std::vector<LabGroup> groups;
    if (!curves.empty()) {
      groups = read_lab_groups(curves, declared);
      setup.targets = targets_from_curves(groups, setup.features, noise);
      for (const auto& g : groups) setup.normal_stresses_kPa.push_back(g.normal_stress_kPa);
    }
    if (!rows.empty()) {
      const auto lab = read_lab_table(table);
      std::vector<double> phi_lo, phi_hi, phi_avg;
      for (const auto& name : rows) {
        const LabRow* row = nullptr;
        for (const auto& x : lab)
          if (x.designation == name && x.material == material) row = &x;
        if (!row) throw InputError(where + ": Lab/table rows: no row '" + name + "' of " + material + " in " + table);
        Target t;
        t.normal_stress_kPa = row->normal_stress_kPa;
        t.feature = "peak";
        t.mean = 0.5 * (row->peak_shear_stress_min_kPa + row->peak_shear_stress_max_kPa);
        t.sd = std::max(0.5 * (row->peak_shear_stress_max_kPa - row->peak_shear_stress_min_kPa), noise.stress_kPa);
        t.scatter_source = "table range (half)";
        setup.targets.push_back(t);
        if (std::find(setup.normal_stresses_kPa.begin(), setup.normal_stresses_kPa.end(), t.normal_stress_kPa) ==
            setup.normal_stresses_kPa.end())
          setup.normal_stresses_kPa.push_back(t.normal_stress_kPa);
        if (row->phi_average_deg && row->phi_low_deg && row->phi_high_deg) {
          Target p;
          p.feature = "phi_peak";
          p.mean = *row->phi_average_deg;
          p.sd = 0.5 * (*row->phi_high_deg - *row->phi_low_deg);
          p.scatter_source = "table range (half)";
          setup.targets.push_back(p);
        }
      }
    }
    if (ensemble) {
      es.replicates = SIZE_MAX;
      for (const auto& g : groups) es.replicates = std::min(es.replicates, g.files.size());
      if (es.replicates < 2)
        throw InputError(where + ": Lab/curves: " + std::to_string(es.replicates) +
                         " replicate(s) at one normal stress; the ensemble method needs at least 2 per stress");
      check_ensemble_settings(es, where + ": Ensemble");
      dem::prepare_output_folder(out, overwrite);
      ProcessRunner runner(exe, baseline, cache, jobs, std::cout);
      std::vector<std::string> keys;
      for (const auto& t : setup.targets) keys.push_back(t.key());
      // Whole-curve components need the vertical column.
      for (const auto& g : groups)
        if (g.curves.front().vertical_mm.empty()) es.components = 0;
      const EnsembleLibrary lib =
          build_ensemble_library(keys, setup.normal_stresses_kPa, setup.effects, setup.features, noise, es, runner, std::cout);
      const auto pcs = pc_targets(lib, groups);
      setup.targets.insert(setup.targets.end(), pcs.begin(), pcs.end());
      const EnsembleDiagnosis d = diagnose_ensemble(lib, setup.targets, es);
      const auto shrink = realise_ensemble(lib, d, setup.targets, es, runner, std::cout);
      ensemble_report(out, lib, d, setup.targets, baseline, shrink);
      std::cout << "\n" << d.decision.text << "\ndiagnose: report " << out << "/report.md (" << runner.runs_started()
                << " simulations run, " << runner.runs_cached() << " cached)" << std::endl;
      return 0;
    }
    dem::prepare_output_folder(out, overwrite);
    std::cout << "diagnose: " << setup.targets.size() << " lab targets at " << setup.normal_stresses_kPa.size()
              << " normal stress(es); " << setup.effects.size() << " effects; cache " << cache << std::endl;
    ProcessRunner runner(exe, baseline, cache, jobs, std::cout);
    const DiagnosisOutcome o = run_diagnosis(setup, runner, std::cout);
    report(out, o, groups, findings, noise, setup.features, baseline, setup.effects);
    plot(out);
    std::cout << "\n" << o.diagnosis.verdict << "\n";
    for (const auto& e : o.diagnosis.explanation) std::cout << "  - " << e << "\n";
    std::cout << "diagnose: report " << out << "/report.md (" << runner.runs_started() << " simulations run, "
              << runner.runs_cached() << " cached)" << std::endl;
    return 0;
  } catch (const std::exception& e) {
    // Bad input (analysis or dem InputError, one type or two) exits with 2, anything else with 1.
    std::cerr << "diagnose: error: " << e.what() << std::endl;
    const bool bad = dynamic_cast<const InputError*>(&e) || dynamic_cast<const dem::InputError*>(&e);
    return bad ? kBadInput : 1;
  }
}
