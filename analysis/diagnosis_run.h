#pragma once
// Running the simulations a diagnosis needs: the baseline, each effect over its prior, the
// best effect again (realised shrink), and the blind check that generates synthetic lab data
// with a hidden effect. Simulations are scenario runs (the direct_shear executable) started as
// parallel processes and cached by a hash of their parameter text, so an interrupted diagnosis
// resumes where it stopped.
#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/diagnosis.h"
#include "analysis/result_store.h"
#include "analysis/stochastic.h"

namespace analysis {

// One simulation: the baseline with extra settings.
struct RunSpec {
  std::vector<std::pair<std::string, std::string>> settings;  // "Subsection/entry" = value
  // false: shear the shared specimen of (seed, normal stress); true: shear a specimen prepared
  // with these settings (by the same preparation job as the baseline's)
  bool own_preparation = false;
  std::uint64_t seed = 1;        // Particles/seed: the specimen realisation
  double normal_stress_kPa = 50.0;
};

// A simulated curve with the cap tilt in the shear plane, in the convention of the lab column
// kTiltColumn (shear.csv's cap_tilt_y_rad; empty where the run did not record it), and the
// void ratio of its specimen at the start of the shear (shear.csv's first void_ratio; NaN where
// the run did not record it).
struct SimCurve : ShearCurve {
  std::vector<double> cap_tilt_rad;
  double void_ratio = std::numeric_limits<double>::quiet_NaN();
};
inline SimCurve sim_curve(ShearCurve c, std::vector<double> tilt = {}) { return SimCurve{std::move(c), std::move(tilt)}; }

class SimulationRunner {
 public:
  virtual ~SimulationRunner() = default;
  // The shear curves (with the cap tilt) of the runs, in order; nullopt for a run that failed.
  virtual std::vector<std::optional<SimCurve>> run(const std::vector<RunSpec>& runs) = 0;
};

// Runs `executable run.prm` per simulation, up to `jobs` at a time, in cache_dir/<hash>/, each
// on `ranks` MPI ranks (`mpirun -np ranks executable run.prm`; 1: serial). A run
// whose cache_dir/<hash>.done exists is not repeated. A run on several ranks is another
// realisation than the serial one (the sums round otherwise), so the rank count is part of its
// cache key (of runs on more than one rank; serial keys are those without it). Every specimen is prepared first by one
// preparation path (the baseline run, with a preparation-stage run's settings, stopped just
// after preparation) and loaded with Checkpoint/specimen by the shear run.
class ProcessRunner : public SimulationRunner {
 public:
  ProcessRunner(std::string executable, std::string baseline_prm, std::string cache_dir, int jobs,
                std::ostream& progress, int ranks = 1);
  std::vector<std::optional<SimCurve>> run(const std::vector<RunSpec>& runs) override;
  // The .prm text of a run (without its output folder), as hashed.
  std::string parameter_text(const RunSpec& r, const std::string& specimen) const;
  // The cache key of a run's parameter text: a hash of it and of the baseline's text.
  std::string cache_key(const std::string& text) const;
  // The text with the cache and baseline paths written @cache and @baseline.
  std::string portable_text(const std::string& text) const;
  // What the key hashes beside the baseline's text: the portable text, and the rank count of a
  // run on more than one rank.
  std::string keyed_text(const std::string& text) const;
  std::size_t runs_started() const { return started_; }
  std::size_t runs_cached() const { return cached_; }
  // Runs found in a result store (docs/diagnosis.md, "Result store") are taken from it, not
  // simulated: their shear.csv is written into the cache. With `record`, every shear run that
  // succeeds is added to the store file after each run() (merged, written atomically).
  // Throws InputError if the store cannot be read (a missing file is an empty store when
  // recording, an error otherwise).
  void use_result_store(const std::string& path, bool record);
  std::size_t runs_from_store() const { return from_store_; }

  // One process: a specimen preparation (product specimen.ckpt) or a shear run (shear.csv).
  struct Job {
    std::string hash, text;
    std::string product;  // the file that marks success: shear.csv, or specimen.ckpt of a preparation
    std::size_t after = SIZE_MAX;  // a job (the specimen) that must succeed first
  };
  // The jobs of runs: every run shears a specimen prepared by the same preparation job (the
  // baseline stopped after preparation, with the run's settings where it is a preparation-stage
  // run, else shared per seed and normal stress); job_of[k] is the shear job of run k.
  std::vector<Job> plan(const std::vector<RunSpec>& runs, std::vector<std::size_t>& job_of) const;
  // The folder of a job's outputs (shear.csv, specimen.ckpt).
  std::string folder_of(const Job& j) const { return cache_ + "/" + j.hash; }

 private:
  // Runs the jobs not yet done, `jobs_` at a time, each once its `after` job has succeeded,
  // in list order otherwise; returns, per job, whether it succeeded.
  std::vector<bool> execute(const std::vector<Job>& jobs);
  // Recording into the result store: adds a finished shear run; writes what was added.
  void record(const Job& j);
  void write_store();
  std::string executable_, baseline_, baseline_text_, cache_;
  int jobs_, ranks_;
  std::ostream& log_;
  std::size_t started_ = 0, cached_ = 0, from_store_ = 0;
  ResultStore store_;
  std::string store_path_;  // the store file, when recording
  std::size_t unwritten_ = 0;
  std::chrono::steady_clock::time_point last_write_ = std::chrono::steady_clock::now();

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

// ---------------------------------------------------------------------------------------------
// Ensemble method (docs/diagnosis.md, "Ensemble method"): seed ensembles, a noise model, an
// emulator per effect, implausibility, evidence, collinearity, detectability
// ---------------------------------------------------------------------------------------------

struct EnsembleSettings {
  std::size_t noise_seeds = kMinNoiseEnsemble;  // baseline seeds of the noise model, per stress
  std::size_t heldout_seeds = 10;   // further baseline seeds: the null sets of the threshold
  std::size_t seeds = 6;            // S: seeds per design point (the first S noise seeds: common random numbers)
  std::size_t magnitudes = kMinEmulatorMagnitudes;  // design points per effect, evenly spaced on the prior scale
  std::uint64_t first_seed = 1;     // noise seeds first_seed ..; held-out seeds follow them
  double false_rate = 0.05;         // false-attribution rate the threshold is set for
  std::size_t max_null_sets = 2000;  // held-out replicate sets used for the threshold
  std::size_t replicates = 3;       // n of the lab data the threshold is set for
  std::size_t components = kDefaultPrincipalComponents;  // principal components per stress (0: none)
  std::size_t realise_seeds = 8;    // seeds of the realised shrink (0: not realised); at most noise_seeds
  bool tilt = false;                // blind cases: the synthetic lab records the cap tilt
  // Log Bayes factor of the best effect with its partner over the best alone for the answer
  // "a pair" where the best survives (DecisionSettings::pair_threshold; default never).
  double pair_threshold = std::numeric_limits<double>::infinity();
  // Instead: the pair answered by the realised pair test (realised_pair_test) at the
  // false-attribution rate false_rate; needs realise_seeds >= 2.
  bool pair_test_realised = false;
  // The design's seeds as blocks of the emulators (QuadraticEmulator, "Blocks"): the runs of one
  // seed share a specimen at every magnitude, so the emulated mean carries the seeds' mean
  // offset and its lack of fit is judged against the within-seed error.
  bool seed_blocks = false;
  // Model discrepancy (Kennedy & O'Hagan 2001) of a model that differs from the laboratory's
  // specimen in a known way (e.g. its size), per curve feature at every stress: the lab value
  // is taken as the model's times (1 + offset) with an independent sd of `sd` times the
  // baseline mean (issue 13, item 11). Empty: none.
  struct Discrepancy {
    std::string feature;
    double offset = 0.0, sd = 0.0;  // relative to the baseline ensemble mean of the observable
  };
  std::vector<Discrepancy> discrepancy;
};

// Reads "feature offset sd, ..." (e.g. "peak -0.05 0.03"): relative offsets and sds of curve
// features. Throws InputError naming `where` for an unknown feature, a malformed item, an sd
// below 0 or an offset at or below -1.
std::vector<EnsembleSettings::Discrepancy> parse_discrepancy(const std::string& text, const std::string& where);

// Throws InputError (naming `where`, e.g. "run.prm: Ensemble") for settings the method refuses:
// fewer noise seeds than the noise model's minimum, fewer magnitudes than the emulator's, fewer
// than 2 seeds per design point or replicates, a design needing more seeds than the noise
// ensemble holds, or too few held-out sets for the false-attribution rate.
void check_ensemble_settings(const EnsembleSettings& e, const std::string& where);

// What the ensemble runs give, independent of the lab data: per observable (keys), the
// baseline noise model, the held-out baseline seeds, and an emulator per effect.
struct EnsembleLibrary {
  std::vector<std::string> keys;  // observables, e.g. "peak @ 50 kPa", then "pc1 @ 50 kPa", ...
  std::vector<double> normal_stresses_kPa;
  FeatureSettings features;
  MeasurementNoise instrument;
  std::uint64_t first_seed = 1;
  // Principal components of the resampled stress and vertical curves, per stress (empty: none),
  // fitted to the noise seeds; the grid spans span_mm (the shortest of those curves).
  std::vector<CurveBasis> bases;
  std::vector<double> span_mm;
  NoiseModel noise;
  Eigen::MatrixXd noise_rows;              // rows: the noise seeds that ran
  std::vector<std::size_t> noise_row_seed;  // seed offset s (seed first_seed + s) of each row
  Eigen::MatrixXd heldout;  // rows: held-out baseline seeds
  Eigen::VectorXd floor;    // instrument floor per observable
  std::vector<const Effect*> effects;
  // Copies of the effects with a void-ratio prior, their map to the control set from the
  // design's void ratio reached (effects points to them; shared, so a copied library keeps them).
  std::vector<std::shared_ptr<const Effect>> mapped_effects;
  std::vector<QuadraticEmulator> emulators;  // per effect
  // The void ratio the specimens reached (issue 13, item 5): per stress the noise seeds' mean
  // and sd at the start of the shear; per effect and design magnitude the shift from that mean,
  // over the seeds and stresses (runs without a recorded void ratio are left out).
  struct VoidRatioReached {
    double u = 0.0, mean_shift = 0.0, sd = 0.0;
    std::size_t runs = 0;
  };
  std::vector<double> baseline_void_ratio, baseline_void_ratio_sd;  // per stress
  std::vector<std::vector<VoidRatioReached>> void_ratio_reached;    // per effect, per design magnitude
  // Correction to a reference model (issue 13, items 10 and 11; empty: none): per observable
  // the offset of the reference baseline's seed mean from this library's baseline mean, and the
  // variance of that offset. The lab data are compared with this library's emulators plus the
  // offset (correct_to_reference).
  Eigen::VectorXd reference_offset, reference_variance;
  std::string reference_model;
  std::size_t reference_seeds = 0;
  // Each effect's design magnitudes in its own units (the runs' parameter values).
  std::vector<std::vector<double>> design_magnitudes;
  // A scale per effect and stress on the effects' shifts (issue 13, item 10: multi-fidelity
  // beyond a constant offset, Kennedy & O'Hagan 2000's rho), measured by paired reference runs
  // of each effect at one design magnitude (correct_to_reference with effect seeds); empty:
  // none (rho = 1). Then every emulator predicts mean + rho (prediction - mean), its
  // covariance scaled by rho^2, plus the variance of rho times the shift's outer product.
  struct ReferenceScale {
    double magnitude = 0.0;             // the design magnitude run at the reference (effect units)
    std::size_t pairs = 0;              // paired seeds that ran
    std::vector<double> rho, rho_sd;    // per stress (normal_stresses_kPa)
    std::vector<double> chi2;           // per stress: misfit of the scaled shift, over its observables
    std::vector<std::size_t> observables;  // per stress: how many
  };
  std::vector<ReferenceScale> reference_scale;  // per effect
  std::vector<std::size_t> key_stress;          // per observable: its stress's index
  // Effect k's emulator at u, with the reference scale where there is one.
  EmulatorPrediction predict(std::size_t k, double u) const;
  std::vector<Detectability> detectability;  // per effect, 2 replicate sd
  std::size_t seeds = 0;                     // S
  std::size_t simulations = 0;
};

// Runs the baseline noise and held-out seeds and every effect's design (magnitudes x seeds) at
// all stresses, and fits the noise model and the emulators over the observables `keys`
// (target keys; a run lacking one is dropped). Throws InputError when too few runs succeed.
EnsembleLibrary build_ensemble_library(const std::vector<std::string>& keys, const std::vector<double>& stresses,
                                       const std::vector<Effect>& effects, const FeatureSettings& fs,
                                       const MeasurementNoise& noise, const EnsembleSettings& e,
                                       SimulationRunner& runner, std::ostream& log);

// Corrects a library to a reference model that the lab specimen resembles better (a larger
// specimen of the same physics): runs the reference baseline (`runner`'s baseline) on `seeds`
// seeds (the library's first seeds) at the library's stresses, observes them as the library's
// baseline is observed (same instrument noise streams and curve bases), and sets the
// library's reference offset to their mean minus the library's baseline mean, with variance
// s^2 / seeds + Sigma_ii / N (an additive multi-fidelity correction with a constant offset,
// Kennedy & O'Hagan 2000, rho = 1). With effect_seeds > 0 each effect also runs at the
// reference on the first effect_seeds of those seeds at the design magnitude where the library
// shows it most (the largest whitened shift), paired with the reference baseline of the same
// seed (same instrument noise stream), and the library's reference_scale gets per stress the
// rho that maps the library's shift onto the reference's: generalised least squares over that
// stress's observables (the library's noise correlation with the paired differences' variances,
// plus the emulator's covariance) with a prior rho ~ N(1, 1), so an effect that neither model
// shows keeps rho near 1 with sd near 1. Throws InputError with fewer than 2 reference seeds
// run, effect_seeds above seeds, or an effect with fewer than 2 paired seeds run.
void correct_to_reference(EnsembleLibrary& lib, const std::string& name, std::size_t seeds, SimulationRunner& runner,
                          std::ostream& log, std::size_t effect_seeds = 0);

struct EnsembleDiagnosis {
  Decision decision;
  double threshold = 0.0;  // of the statistic T, from the held-out baseline seeds
  // The realised pair test (realised_pair_test), where it ran: the seeds run at each mode, the
  // log likelihood ratio of the pair's runs over the best effect's alone, and its cutoff.
  bool pair_test = false;
  std::size_t pair_test_seeds = 0;
  double pair_test_log_ratio = 0.0, pair_test_cutoff = 0.0;
  Eigen::VectorXd y;       // lab means of the observables
  Eigen::VectorXd offset;  // the discrepancy's offset, taken off y in the comparison (zero: none)
  std::size_t replicates = 0;
};

// Decides from lab targets (their keys must be the library's): the observation is the vector of
// lab means with covariance (noise model) / n, n the targets' smallest replicate count (at
// least 2); the threshold of "no effect needed" is set on held-out baseline seeds averaged in
// sets of n at the stated false-attribution rate.
EnsembleDiagnosis diagnose_ensemble(const EnsembleLibrary& lib, const std::vector<Target>& targets,
                                    const EnsembleSettings& e);

// The realised pair test (issue 13, item 3; EnsembleSettings::pair_test_realised): where the
// best effect survives and its best partner's pair has the larger evidence (emulated log Bayes
// factor above 0), the best effect alone at its mode and the pair at the pair's mode are run on
// the first realise_seeds noise seeds, and their realised means (the baseline mean plus the
// paired shifts' mean, with its variance) are compared with the lab data by the likelihood
// ratio: the pair is the answer when log L(pair) - log L(best) exceeds half the chi-squared
// quantile with one degree of freedom (the pair's second magnitude) at 1 - false_rate. The runs,
// not the emulators, decide: an emulator's lack of fit between its design magnitudes, which a
// partner's free magnitude takes up, does not enter (docs/diagnosis.md, "The realised pair
// test"). d is decided again when the pair wins; the verdict states the test either way. Leaves
// d unchanged where the setting is off or no partner's pair has the larger evidence.
void realised_pair_test(const EnsembleLibrary& lib, const std::vector<Target>& targets, const EnsembleSettings& e,
                        EnsembleDiagnosis& d, SimulationRunner& runner, std::ostream& log);

// Runs of effects at unit magnitudes together on the first `seeds` noise seeds (at most those
// that ran), observed as the library observes its runs with the instrument noise of the paired
// baseline run: rows of all observables of the effect runs and of the paired baseline runs.
struct RealisedRuns {
  std::size_t seeds = 0;  // seeds run
  std::vector<Eigen::VectorXd> effect, baseline;
};
RealisedRuns realised_runs(const EnsembleLibrary& lib, const std::vector<std::pair<std::size_t, double>>& realised,
                           std::size_t seeds, SimulationRunner& runner, std::ostream& log, const std::string& why);

// The observables of all curve features (and the tilt features if tilt) at every stress (keys
// for a blind set).
std::vector<std::string> all_feature_keys(const std::vector<double>& stresses, bool tilt = false);

// Principal-component targets of lab replicate groups in the library's bases ("pc1 @ 50 kPa",
// ...: replicate mean and sd of the whitened scores). Empty when the library has no bases.
// Throws InputError naming the file for a curve shorter than the grid or without a vertical
// column, or a stress the library was not built at.
std::vector<Target> pc_targets(const EnsembleLibrary& lib, const std::vector<LabGroup>& groups);

// Realised shrink (issue 13, item 7): the best effect of an attribution (one effect or a set)
// at its posterior mode, re-run on the first e.realise_seeds noise seeds at the library's
// stresses, compared pairwise with those seeds' baseline runs (shrink_estimate). nullopt when
// the answer attributes nothing, realise_seeds is 0 or fewer than 2 paired seeds ran.
std::optional<ShrinkEstimate> realise_ensemble(const EnsembleLibrary& lib, const EnsembleDiagnosis& d,
                                               const std::vector<Target>& targets, const EnsembleSettings& e,
                                               SimulationRunner& runner, std::ostream& log);

// One case of a fixed blind case list: an effect (or two, "a+b"), magnitudes, replicate seeds,
// stresses and noise.
struct BlindListCase {
  std::vector<std::string> effects;  // empty: no effect
  std::vector<double> magnitudes;
  std::vector<std::uint64_t> replicate_seeds;
  std::vector<double> stresses_kPa;
  MeasurementNoise noise;
  std::size_t line = 0;
};

// Reads a case list: CSV lines "effect, magnitude, replicate seeds, stresses, noise stress
// kPa, noise vertical mm" (seeds and stresses separated by blanks; a pair as "a+b" with
// magnitudes "m1+m2"; "none" with magnitude "-"). Throws InputError naming the file and line for
// an unknown effect (listing the known ones), a magnitude outside the effect's prior or bounds,
// fewer than 2 replicate seeds, a stress that is not one of `stresses` (the ensemble is built
// there) or not positive, negative noise, or a malformed line.
std::vector<BlindListCase> read_blind_case_list(const std::string& path, const std::vector<Effect>& effects,
                                                const std::vector<double>& stresses);

// Random draws as list cases: cycling through the effects and "none", magnitudes uniform on
// each prior scale, replicates seeds of their own per case, all stresses.
std::vector<BlindListCase> draw_blind_list(const std::vector<Effect>& effects, std::size_t cases,
                                           std::size_t replicates, std::uint64_t first_replicate_seed,
                                           std::uint64_t rng_seed, const std::vector<double>& stresses,
                                           const MeasurementNoise& noise);

struct EnsembleBlindCase {
  BlindListCase truth;
  bool detectable = false;  // the emulated shift at the truth exceeds 2 replicate sd somewhere
  double shift_sd = 0.0;    // largest emulated shift, replicate sd
  Answer answer = Answer::no_effect_needed;
  std::vector<std::string> set;   // effects named
  std::string best;               // best by evidence
  std::vector<std::string> top2;  // the two best by evidence
  double u_true = 0, u_low = 0, u_high = 0;  // of the best, unit scale (single effect cases)
  bool right = false, covered = false;
  std::optional<ShrinkEstimate> shrink;  // realised shrink of an attribution (realise_seeds > 0)
  std::string text;
};

struct EnsembleBlindScores {
  std::size_t detectable = 0, detectable_right = 0;      // single effects above detectability
  std::size_t undetectable = 0, undetectable_right = 0;  // single effects below it
  std::size_t pairs = 0, pairs_right = 0;                // both members in the top 2 by evidence
  std::size_t none = 0, false_attributions = 0;
  std::size_t intervals = 0, covered = 0;                // magnitude inside the 90 % interval
  // Realised shrink within +-15 % of the predicted, over attributions whose predicted shrink
  // exceeds twice its standard error (issue 13).
  std::size_t shrink_checked = 0, shrink_within = 0;
};

// Runs every case's replicates (its effect at its magnitude on its own seeds, at its stresses),
// adds the case's instrument noise, writes lab CSV files in folder/case_NN/, diagnoses them from
// those files with the library, and scores on detectability (docs/diagnosis.md). Writes
// folder/blind_cases.csv.
EnsembleBlindScores run_blind_ensemble(std::vector<EnsembleBlindCase>& cases, const EnsembleLibrary& lib,
                                       const std::vector<Effect>& effects, const FeatureSettings& fs,
                                       const EnsembleSettings& e, SimulationRunner& runner,
                                       const std::string& folder, std::ostream& log);

std::string ensemble_blind_markdown(const std::vector<EnsembleBlindCase>& cases, const EnsembleBlindScores& s);

// The detectability table of a library as Markdown (effect, smallest detectable magnitude, observable).
std::string detectability_markdown(const EnsembleLibrary& lib);

// The shift of the void ratio reached at unit magnitude u of effect k of the library: linear
// between its design magnitudes' mean shifts (NaN without recorded void ratios).
double void_ratio_shift_at(const EnsembleLibrary& lib, std::size_t k, double u);

// The void ratios reached as Markdown: the baseline's per stress (mean and seed sd), and per
// preparation-stage effect and design magnitude the mean shift and its sd over the runs.
std::string void_ratio_markdown(const EnsembleLibrary& lib);

}  // namespace analysis
