#include "scenarios/diagnose/diagnose_report.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>

#include "dem/errors.h"
#include "io/number_format.h"
#include "io/resources.h"

namespace diagnose {

using namespace analysis;
namespace fs = std::filesystem;

std::string number_or_dash(double v, int digits) { return std::isfinite(v) ? dem::format_number(v, digits) : "-"; }

namespace {

std::string f3(double v, int digits = 3) { return number_or_dash(v, digits); }

void write_curve(const std::string& path, const ShearCurve& c) {
  std::ofstream o(path);
  o << "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n";
  for (std::size_t i = 0; i < c.displacement_mm.size(); ++i)
    o << c.displacement_mm[i] << "," << c.shear_stress_kPa[i] << ","
      << (c.vertical_mm.empty() ? 0.0 : c.vertical_mm[i]) << "\n";
}

std::string unit_magnitude(const Effect& e, double u) { return e.format(e.from_unit(u)); }

}  // namespace

void plot(const std::string& folder) {
  std::string script;
  try {
    script = dem::resource_path("scripts/plot_diagnosis.py");
  } catch (const dem::InputError& e) {
    std::cerr << "diagnose: warning: the plots were not made (" << e.what() << ")" << std::endl;
    return;
  }
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + folder + "' > '" + folder + "/plot.log' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::cerr << "diagnose: warning: the plots were not made (needs /usr/bin/python3 with matplotlib; see "
              << folder << "/plot.log)" << std::endl;
}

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

namespace {
std::string discrepancy_text(const std::vector<EnsembleSettings::Discrepancy>& ds) {
  if (ds.empty()) return "";
  std::string s = "Model discrepancy (Ensemble/discrepancy; the lab value as the model's times 1 + offset, +- sd, of the "
                  "baseline mean, at every stress; the offset is taken off the lab means and the variance added to theirs):";
  for (std::size_t k = 0; k < ds.size(); ++k)
    s += (k ? "; " : " ") + ds[k].feature + " offset " + f3(ds[k].offset) + ", sd " + f3(ds[k].sd);
  return s + ".\n\n";
}
}  // namespace

void ensemble_report(const std::string& folder, const EnsembleLibrary& lib, const EnsembleDiagnosis& d,
                     const std::vector<Target>& targets, const std::string& baseline,
                     const std::optional<ShrinkEstimate>& shrink,
                     const std::vector<EnsembleSettings::Discrepancy>& es_discrepancy) {
  const Decision& dc = d.decision;
  std::ofstream r(folder + "/report.md");
  r << "# Sim-to-real gap diagnosis (ensemble method)\n\nBaseline: `" << baseline << "`; " << lib.simulations
    << " simulations: " << lib.noise.ensemble << " noise seeds and " << lib.heldout.rows()
    << " held-out seeds of the baseline, " << lib.seeds << " seeds per design point. Lab: " << d.replicates
    << " replicates per normal stress.\n\n"
    << "## Verdict\n\n" << answer_name(dc.answer) << ": " << dc.text << "\n\n"
    << "Statistic T (log Bayes factor of the best effect against none): " << f3(dc.statistic)
    << "; threshold from the held-out seeds: " << f3(d.threshold) << ". Baseline implausibility: "
    << f3(dc.baseline_implausibility) << " (cutoff " << f3(dc.cutoff) << " on the largest of " << d.y.size() << " observables). Noise model shrinkage: "
    << f3(lib.noise.shrinkage, 2) << ".\n\n"
    << discrepancy_text(es_discrepancy)
    << "## Effects\n\n| effect | log evidence - log evidence(none) | min implausibility | ruled out | magnitude (mode) | 90 % interval | void ratio shift at the mode (interval) |\n"
       "|---|---|---|---|---|---|---|\n";
  for (const auto& f : dc.fits) {
    std::size_t k = 0;
    while (k + 1 < lib.effects.size() && lib.effects[k]->name != f.effect) ++k;
    const Effect* e = lib.effects[k];
    // A preparation-stage effect states the void ratio its specimens reached (the design runs'
    // mean shift from the baseline, between design magnitudes linear).
    const double de = e->preparation ? void_ratio_shift_at(lib, k, f.u_map) : std::numeric_limits<double>::quiet_NaN();
    r << "| " << f.effect << " | " << f3(f.log_evidence - dc.log_evidence_none) << " | " << f3(f.min_implausibility)
      << " | " << (f.min_implausibility > dc.cutoff ? "yes" : "no") << " | " << unit_magnitude(*e, f.u_map)
      << " | " << unit_magnitude(*e, f.u_low) << " - " << unit_magnitude(*e, f.u_high) << " | "
      << (std::isfinite(de) ? f3(de, 2) + " (" + f3(void_ratio_shift_at(lib, k, f.u_low), 2) + " - " +
                                  f3(void_ratio_shift_at(lib, k, f.u_high), 2) + ")"
                            : std::string("-"))
      << " |\n";
  }
  if (!dc.pairs.empty()) {
    // Additive model of the two emulators: the best candidates' pairs where no single effect
    // survives, else the best survivor with each partner.
    r << (dc.survivors.empty() ? "\n## Pairs (additive model; fitted because every single effect is ruled out)\n\n"
                               : "\n## Pairs (additive model): the best effect with each partner outside its collinear set\n\n")
      << "| pair | log evidence - log evidence(none) | min implausibility | ruled out | magnitudes (mode) | 90 % intervals |\n"
         "|---|---|---|---|---|---|\n";
    auto effect = [&](const std::string& n) {
      return *std::find_if(lib.effects.begin(), lib.effects.end(), [&](const Effect* x) { return x->name == n; });
    };
    for (const PairFit& p : dc.pairs) {
      const Effect *a = effect(p.a), *b = effect(p.b);
      r << "| " << p.a << " + " << p.b << " | " << f3(p.log_evidence - dc.log_evidence_none) << " | "
        << f3(p.min_implausibility) << " | " << (p.min_implausibility > dc.cutoff ? "yes" : "no") << " | "
        << unit_magnitude(*a, p.u_map) << ", " << unit_magnitude(*b, p.v_map) << " | " << unit_magnitude(*a, p.u_low)
        << " - " << unit_magnitude(*a, p.u_high) << ", " << unit_magnitude(*b, p.v_low) << " - "
        << unit_magnitude(*b, p.v_high) << " |\n";
    }
    if (d.pair_test)
      r << "\nRealised pair test: " << dc.set.front() << " alone and the pair with "
        << (dc.answer == Answer::pair ? dc.set.back() : dc.partner) << " run at their modes on " << d.pair_test_seeds
        << " seeds; log likelihood ratio of the pair's runs over " << dc.set.front() << "'s "
        << f3(d.pair_test_log_ratio) << " against the cutoff " << f3(d.pair_test_cutoff) << ".\n";
  }
  const bool ref = lib.reference_offset.size() == static_cast<Eigen::Index>(lib.keys.size());
  if (ref)
    r << "\n## Reference model\n\nThe library is corrected to `" << lib.reference_model << "` by the offset of its "
      << lib.reference_seeds << " baseline seeds per stress from the baseline's mean (added to every emulator; its "
         "variance, the two means' standard errors, added to the lab mean's). Columns below.\n";
  if (ref && !lib.reference_scale.empty()) {
    r << "\nEach effect's shift is scaled per stress by rho, from paired runs of the effect at the reference model (one "
         "design magnitude, paired with the reference baseline of the same seed): rho = 1 when the effect shifts both "
         "models alike; chi2 is the misfit of the scaled shift over that stress's observables (about their number when "
         "one scale fits them all).\n\n| effect | magnitude run | paired seeds |";
    for (double x : lib.normal_stresses_kPa) r << " rho at " << f3(x, 4) << " kPa (chi2 / observables) |";
    r << "\n|---|---|---|";
    for (std::size_t j = 0; j < lib.normal_stresses_kPa.size(); ++j) r << "---|";
    r << "\n";
    for (std::size_t k = 0; k < lib.reference_scale.size(); ++k) {
      const auto& sc = lib.reference_scale[k];
      r << "| " << lib.effects[k]->name << " | " << f3(sc.magnitude, 4) << " | " << sc.pairs << " |";
      for (std::size_t j = 0; j < sc.rho.size(); ++j)
        r << " " << f3(sc.rho[j], 3) << " +- " << f3(sc.rho_sd[j], 2) << " (" << f3(sc.chi2[j], 3) << " / "
          << sc.observables[j] << ") |";
      r << "\n";
    }
  }
  r << "\n## Observables\n\n| observable | lab mean | baseline ensemble mean | replicate sd (noise model) | gap (replicate sd) |"
    << (ref ? " reference offset (sd) | gap after the offset (replicate sd) |" : "") << "\n|---|---|---|---|---|"
    << (ref ? "---|---|" : "") << "\n";
  for (std::size_t t = 0; t < targets.size(); ++t) {
    const auto it = std::find(lib.keys.begin(), lib.keys.end(), targets[t].key());
    const auto k = static_cast<Eigen::Index>(it - lib.keys.begin());
    const double sd = std::sqrt(lib.noise.covariance(k, k));
    r << "| " << targets[t].key() << " (" << feature_unit(targets[t].feature) << ") | " << f3(targets[t].mean, 4) << " | "
      << f3(lib.noise.mean(k), 4) << " | " << f3(sd) << " | " << f3((targets[t].mean - lib.noise.mean(k)) / sd) << " |";
    if (ref)
      r << " " << f3(lib.reference_offset(k), 3) << " (" << f3(std::sqrt(lib.reference_variance(k)), 2) << ") | "
        << f3((targets[t].mean - lib.noise.mean(k) - lib.reference_offset(k)) / sd) << " |";
    r << "\n";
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
      << " seeds re-run with " << (dc.answer == Answer::pair ? dc.set[0] + " and " + dc.set[1] + " together" : dc.set.front())
      << " at its mode, paired with the same baseline seeds; jackknife standard "
      "error).\n";
  else
    r << "Not realised (no attribution, or Ensemble/realise seeds = 0).\n";
  r << "\n## Detectability at this specimen size\n\n" << detectability_markdown(lib)
    << "\n## Void ratio reached\n\n" << void_ratio_markdown(lib);
}

}  // namespace diagnose
