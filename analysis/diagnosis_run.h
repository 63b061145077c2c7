#pragma once
// Running the simulations a diagnosis needs: the baseline, each effect over its prior, the
// best effect again (realised shrink), and the blind check that generates synthetic lab data
// with a hidden effect. Simulations are scenario runs (the direct_shear executable) started as
// parallel processes and cached by a hash of their parameter text, so an interrupted diagnosis
// resumes where it stopped.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/diagnosis.h"

namespace analysis {

// One simulation: the baseline with extra settings.
struct RunSpec {
  std::vector<std::pair<std::string, std::string>> settings;  // "Subsection/entry" = value
  bool own_preparation = false;  // false: shear a shared specimen of (seed, normal stress)
  std::uint64_t seed = 1;        // Particles/seed: the specimen realisation
  double normal_stress_kPa = 50.0;
};

class SimulationRunner {
 public:
  virtual ~SimulationRunner() = default;
  // The shear curves of the runs, in order; nullopt for a run that failed.
  virtual std::vector<std::optional<ShearCurve>> run(const std::vector<RunSpec>& runs) = 0;
};

// Runs `executable run.prm` per simulation, up to `jobs` at a time, in cache_dir/<hash>/. A run
// whose cache_dir/<hash>.done exists is not repeated. Shared specimens are prepared first
// (the same baseline run, stopped just after preparation) and loaded with Checkpoint/specimen.
class ProcessRunner : public SimulationRunner {
 public:
  ProcessRunner(std::string executable, std::string baseline_prm, std::string cache_dir, int jobs,
                std::ostream& progress);
  std::vector<std::optional<ShearCurve>> run(const std::vector<RunSpec>& runs) override;
  // The .prm text of a run (without its output folder), as hashed.
  std::string parameter_text(const RunSpec& r, const std::string& specimen) const;
  // The cache key of a run's parameter text: a hash of it and of the baseline's text.
  std::string cache_key(const std::string& text) const;
  std::size_t runs_started() const { return started_; }
  std::size_t runs_cached() const { return cached_; }

 private:
  struct Job {
    std::string hash, text;
    std::string product;  // the file that marks success: shear.csv, or specimen.ckpt of a preparation
    std::size_t after = SIZE_MAX;  // a job (the shared specimen) that must succeed first
  };
  // Runs the jobs not yet done, `jobs_` at a time, each once its `after` job has succeeded,
  // in list order otherwise; returns, per job, whether it succeeded.
  std::vector<bool> execute(const std::vector<Job>& jobs);
  std::string executable_, baseline_, baseline_text_, cache_;
  int jobs_;
  std::ostream& log_;
  std::size_t started_ = 0, cached_ = 0;
};

// 64-bit FNV-1a hash as 16 hex digits.
std::string fnv1a_hex(const std::string& s);

struct DiagnosisSetup {
  std::vector<Target> targets;
  std::vector<double> normal_stresses_kPa;  // stresses to simulate
  FeatureSettings features;
  std::vector<Effect> effects;
  int grid_points = 4;  // magnitudes per effect, evenly spaced on the prior scale
  std::uint64_t seed = 1;
  bool realise = true;  // re-run the best effect at its calibrated magnitude
};

struct DiagnosisOutcome {
  Diagnosis diagnosis;
  std::vector<EffectScan> scans;
  std::vector<std::pair<double, ShearCurve>> baseline_curves;  // per normal stress
  std::vector<std::pair<double, ShearCurve>> best_curves;      // realised best effect
  std::optional<GapReport> realised;                           // gaps of the realised run
  double predicted_shrink = 0.0, realised_shrink = 0.0;        // overall gap, sd
};

// Runs the baseline and every effect's grid, calibrates, ranks and (optionally) realises the
// best. Progress goes to log. Throws InputError if the baseline run fails.
DiagnosisOutcome run_diagnosis(const DiagnosisSetup& setup, SimulationRunner& runner, std::ostream& log);

// Features of a set of per-stress curves as a FeatureMap.
FeatureMap features_of(const std::vector<std::pair<double, ShearCurve>>& curves, const FeatureSettings& fs);

// ---------------------------------------------------------------------------------------------
// Blind check
// ---------------------------------------------------------------------------------------------

struct BlindSettings {
  std::size_t cases = 0;        // 0: every effect once plus one no-effect case
  std::size_t replicates = 3;   // synthetic lab replicates per case (independent specimens)
  std::uint64_t first_replicate_seed = 101;
  std::uint64_t rng_seed = 2026;  // draws of the hidden effects and magnitudes, and the noise
  MeasurementNoise noise;       // added to the synthetic lab curves, and stated to the diagnosis
  double normal_stress_kPa = 50.0;
};

struct BlindCase {
  std::string hidden;  // effect name or "none"
  double magnitude = 0.0;
  std::string diagnosed;  // top-ranked effect or "none"
  double diagnosed_magnitude = 0.0, low = 0.0, high = 0.0;
  double gap_before = 0.0;
  double predicted_shrink = 0.0, realised_shrink = 0.0;
  bool realised = false;
  double magnitude_error = 0.0;  // |u_diagnosed - u_hidden| on the prior scale in [0, 1]
  std::string verdict;
};

struct BlindScores {
  std::size_t effect_cases = 0, correct = 0, none_cases = 0, false_attributions = 0;
  std::size_t shrink_checked = 0, shrink_within = 0;
  double median_magnitude_error = 0.0;  // over correctly identified cases, prior scale
  double top1() const { return effect_cases ? double(correct) / effect_cases : 0.0; }
  double false_rate() const { return none_cases ? double(false_attributions) / none_cases : 0.0; }
  double shrink_rate() const { return shrink_checked ? double(shrink_within) / shrink_checked : 0.0; }
};

// The hidden effects and magnitudes of a blind set: with cases = 0 every effect once and one
// no-effect case; otherwise cycling through the effects and "none", magnitudes drawn uniformly
// on each prior scale.
std::vector<BlindCase> draw_blind_cases(const std::vector<Effect>& effects, const BlindSettings& s);

// Generates synthetic lab data for each case (the model with the hidden effect on independent
// specimens, plus noise) as CSV files in folder/case_NN/, diagnoses each from those files
// alone, and scores the answers. Writes folder/blind_cases.csv.
BlindScores run_blind(std::vector<BlindCase>& cases, const DiagnosisSetup& base, const BlindSettings& s,
                      SimulationRunner& runner, const std::string& folder, std::ostream& log);

// The scores as a Markdown table and summary lines.
std::string blind_table_markdown(const std::vector<BlindCase>& cases, const BlindScores& s);

}  // namespace analysis
