#pragma once
// Statistical building blocks of the ensemble gap diagnosis (docs/diagnosis.md, "Ensemble
// method"): a noise model of the simulator from a seed ensemble (shrunk full covariance), a
// quadratic emulator per effect with its prediction covariance, history-matching
// implausibility, Bayesian evidence over the prior of the magnitude, a collinearity test of
// whitened signatures, the "no effect needed" threshold from held-out baseline seeds, the
// decision between the possible answers, and the smallest detectable magnitude.
//
// Everything works on feature vectors (one entry per observable, e.g. "peak @ 50 kPa") and
// magnitudes on the unit prior scale u in [0, 1] (Effect::to_unit). No simulation is run here.
#include <Eigen/Dense>

#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "analysis/shear_curve.h"  // InputError

namespace analysis {

// ---------------------------------------------------------------------------------------------
// Noise model: the realisation covariance of the feature vector
// ---------------------------------------------------------------------------------------------

// The fewest baseline seeds per normal stress the noise model accepts (issue 13: at least 20;
// with fewer, the shrinkage intensity and the off-diagonal correlations are too unstable).
constexpr std::size_t kMinNoiseEnsemble = 20;

struct NoiseModel {
  Eigen::VectorXd mean;        // ensemble mean of the feature vector
  Eigen::MatrixXd covariance;  // shrunk realisation covariance of one specimen
  double shrinkage = 0.0;      // intensity lambda in [0, 1] toward the diagonal
  std::size_t ensemble = 0;    // seeds behind it
  Eigen::VectorXd sd() const { return covariance.diagonal().cwiseSqrt(); }  // replicate sd
};

// Shrunk covariance of the rows of X (one realisation per row, one feature per column):
// sample covariance with its correlations shrunk toward zero by the Schaefer-Strimmer (2005)
// "target D" estimate of the Ledoit-Wolf intensity. Variances are floored at floor^2 (an
// instrument's resolution; empty: no floor). dof_loss: degrees of freedom used by a fitted mean
// (1 for the ensemble mean, 3 for quadratic-regression residuals). Sets *lambda if given.
Eigen::MatrixXd shrunk_covariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& floor, std::size_t dof_loss = 1,
                                  double* lambda = nullptr);

// Noise model from an ensemble (rows: seeds). Throws InputError when fewer than min_ensemble
// rows are given, saying how many are needed; `what` names the ensemble in the message.
NoiseModel fit_noise_model(const Eigen::MatrixXd& X, const Eigen::VectorXd& floor,
                           std::size_t min_ensemble = kMinNoiseEnsemble, const std::string& what = "the noise model");

// How well a noise model describes realisations it was not fitted to (rows of `heldout`): the
// mean over the rows of the squared whitened distance (h - mean)^T C^-1 (h - mean), divided by its
// expectation p (1 + 1/N) under a model whose covariance is the true one (p observables, N the
// model's seeds); and the same for the observables one at a time (mean of (h_k - mean_k)^2 /
// C_kk over rows and observables, over 1 + 1/N). Both are about 1 for a right covariance (over R
// rows the whole-vector ratio scatters by about sqrt(2 / (R p)), the per-observable one by
// sqrt(2 / (R p)) to sqrt(2 / R), independent to fully correlated observables); a whole-vector
// ratio above the per-observable one says the correlations, not the variances, make the
// covariance too narrow in some directions.
struct HeldoutCalibration {
  double whole = 0.0;       // whole-vector ratio
  double marginal = 0.0;    // per-observable ratio
  std::size_t rows = 0, observables = 0;
};
HeldoutCalibration heldout_calibration(const NoiseModel& m, const Eigen::MatrixXd& heldout);

// Covariance of a comparison of a lab mean of n replicates with a simulated mean of S seeds
// and an emulator prediction: lab / n + simulator / S + emulator (issue 13, item 1).
Eigen::MatrixXd comparison_covariance(const Eigen::MatrixXd& lab, std::size_t n, const Eigen::MatrixXd& simulator,
                                      std::size_t S, const Eigen::MatrixXd& emulator);

// ---------------------------------------------------------------------------------------------
// Emulator: quadratic regression over the magnitude, with its prediction covariance
// ---------------------------------------------------------------------------------------------

// The fewest distinct magnitudes an emulator is fitted to (three parameters plus two degrees
// of freedom to see a lack of fit).
constexpr std::size_t kMinEmulatorMagnitudes = 5;

struct EmulatorPrediction {
  Eigen::VectorXd mean;        // emulated ensemble mean of the features at u
  Eigen::MatrixXd covariance;  // covariance of that mean (estimation of the regression)
};

// y(u) = b0 + b1 u + b2 u^2 per feature, fitted by least squares to every seed run of the
// design (rows of Y, their magnitudes in u). The residual covariance Sigma (shrunk as in
// shrunk_covariance, 3 degrees of freedom lost) is the simulator's realisation covariance
// about the emulated mean; the prediction covariance is h(u) Sigma with
// h(u) = x(u)^T (X^T X)^{-1} x(u), x(u) = (1, u, u^2) (ordinary least squares, e.g.
// Montgomery, Introduction to Linear Regression Analysis, eq. 3.49), plus on its diagonal the
// lack-of-fit variance of the quadratic, estimated against the pure error of the seeds at each
// magnitude (0 where the quadratic fits within the scatter).
//
// Blocks (common random numbers): where the runs of one seed share a specimen at every
// magnitude, `blocks` gives each run's seed. The runs are then a randomised complete block
// design (Montgomery, Design and Analysis of Experiments, ch. 4): y = f(u) + a_s + e, a_s the
// specimen's offset, common to its runs. The fitted mean carries the seeds' mean offset, which
// no number of magnitudes averages away, so the prediction covariance is
// h(u) Sigma_e + (sum_s w_s(u)^2) Sigma_a, with w_s(u) the summed least-squares weights of seed
// s's runs in the prediction (1 / B for B seeds that ran at every magnitude), Sigma_e the
// covariance of the residuals about the quadratic plus seed offsets (shrunk, 3 + B - 1 degrees
// of freedom lost) and Sigma_a the seeds' offset covariance (the variance of their mean
// residuals less Sigma_e's share, floored at 0, with their shrunk correlation). The lack of fit
// is judged against the pure error of the magnitude-plus-seed model, which the seed offsets do
// not inflate. Without blocks every run is independent (Sigma_a = 0), as above.
class QuadraticEmulator {
 public:
  // Throws InputError with fewer than kMinEmulatorMagnitudes distinct magnitudes or when u, Y
  // and a non-empty `blocks` disagree in length.
  QuadraticEmulator(const std::vector<double>& u, const Eigen::MatrixXd& Y, const Eigen::VectorXd& floor,
                    const std::string& what = "an emulator", const std::vector<std::size_t>& blocks = {});
  EmulatorPrediction predict(double u) const;
  // Sigma_e (with blocks) or the residual covariance about the quadratic (without).
  const Eigen::MatrixXd& residual_covariance() const { return sigma_; }
  // Sigma_a: the seeds' offset covariance (empty without blocks).
  const Eigen::MatrixXd& block_covariance() const { return sigma_block_; }
  const Eigen::MatrixXd& coefficients() const { return beta_; }  // 3 x features
  const Eigen::VectorXd& lack_of_fit() const { return lof_; }     // delta^2 per feature
  std::size_t runs() const { return runs_; }
  // The simulator's realisation sd of each feature at u (one specimen, the scatter of the data
  // under the hypothesis u: an effect may widen it, e.g. a free cap tilts by a different amount
  // in every specimen while the fixed cap's tilt sits at the gauge floor). exp of a quadratic
  // in u fitted by least squares to the log of the seeds' sample sd at each design magnitude
  // (each sd floored as Sigma is); empty where fewer than kMinEmulatorMagnitudes magnitudes
  // have 2 or more seeds.
  Eigen::VectorXd realisation_sd(double u) const;

 private:
  Eigen::MatrixXd log_sd_beta_;  // 3 x features; empty: not fitted
  Eigen::MatrixXd beta_, sigma_, sigma_block_;
  Eigen::VectorXd lof_;
  Eigen::Matrix3d xtx_inv_;
  Eigen::MatrixXd design_;              // N x 3: (1, u, u^2) of each run
  std::vector<std::size_t> block_of_;   // each run's block, 0 .. B - 1 (empty: no blocks)
  std::size_t blocks_ = 0;
  std::size_t runs_ = 0;
};

// What an effect's wider scatter adds to the covariance of a lab mean of n replicates (a
// heteroscedastic nugget, as in stochastic kriging: Ankenman, Nelson and Staum 2010): the lab
// mean's covariance under the hypothesis is D Sigma0 D / n with D = diag(max(1, sd_u / sd0)),
// sd0 the sd of the baseline realisation covariance Sigma0, sd_u the realisation sd at the
// hypothesised magnitude (QuadraticEmulator::realisation_sd); the observation already holds
// Sigma0 / n, so D Sigma0 D / n - Sigma0 / n is returned (zero for an empty sd_u or n = 0). A
// narrower scatter than the baseline's is not used (D >= 1): the lab's own scatter is at least
// the baseline's.
Eigen::MatrixXd scatter_excess(const Eigen::MatrixXd& sigma0, const Eigen::VectorXd& sd_u, std::size_t n);

// ---------------------------------------------------------------------------------------------
// Implausibility, evidence, collinearity
// ---------------------------------------------------------------------------------------------

// History-matching cutoff: by Pukelsheim's three-sigma rule at least 95 % of any unimodal
// distribution lies within 3 sd (Craig et al. 1997; Vernon et al. 2010).
constexpr double kImplausibilityCutoff = 3.0;

// The cutoff of the largest of p observables' implausibilities with the false rule-out rate
// that the three-sigma rule has for one (2 (1 - Phi(3)) = 0.27 % for a normal): the c with
// (2 Phi(c) - 1)^p = 2 Phi(3) - 1 (Sidak's correction; exact for p independent normal
// observables, conservative for correlated ones). 3 for p = 1, 3.82 for 20, 4.15 for 80: with
// the cutoff 3 on the maximum of 80 independent observables a true effect is ruled out by
// chance alone in 19 % of data sets.
double implausibility_cutoff(std::size_t p);

// The quantile of the chi-squared distribution with one degree of freedom at `level` in (0, 1):
// c with P(Z^2 <= c) = level, i.e. erf(sqrt(c / 2)) = level (3.84 at 0.95).
double chi2_one_quantile(double level);

// Maximum univariate implausibility max_i |y_i - mu_i| / sqrt(V_ii) (Vernon et al. 2010, eq. 5).
double implausibility(const Eigen::VectorXd& y, const Eigen::VectorXd& mu, const Eigen::MatrixXd& V);

// Log density of the multivariate normal N(y; mu, V).
double log_normal_density(const Eigen::VectorXd& y, const Eigen::VectorXd& mu, const Eigen::MatrixXd& V);

// The observed lab data and the covariance of its own mean (lab / n; the emulator adds its own).
struct Observation {
  Eigen::VectorXd y;
  Eigen::MatrixXd lab_cov;  // covariance of the lab mean: lab realisation covariance / n (+ noise)
};

// A model of the features over the unit magnitude: its emulated mean and covariance.
using EmulatorFn = std::function<EmulatorPrediction(double)>;

// An effect's fit to an observation over its prior (uniform on u in [0, 1]).
struct EffectFit {
  std::string effect;
  double log_evidence = 0.0;         // log of the likelihood integrated over the prior of u
  double min_implausibility = 0.0;   // min over u of implausibility(y, mu(u), lab + emulator)
  double u_map = 0.0;                // posterior mode on the grid
  double u_low = 0.0, u_high = 0.0;  // 90 % posterior interval (5 % and 95 % quantiles)
  std::vector<double> grid, posterior;  // posterior density on the grid (integrates to 1)
};

// Bayesian evidence Z = int_0^1 N(y; mu(u), lab_cov + C(u)) du by the trapezoidal rule on
// `points` grid points, the posterior of u and its 90 % interval, and the minimum implausibility.
EffectFit fit_effect(const std::string& name, const EmulatorFn& emulator, const Observation& obs,
                     std::size_t points = 201);

// A pair of effects (issue 13, item 3) over the unit square of their two magnitudes (u of the
// first, v of the second), under the additive model of their emulators:
// mu_ab(u, v) = mu_a(u) + mu_b(v) - mu_0 (each effect shifts the baseline as it does alone; no
// interaction), covariance C_a(u) + C_b(v) + C_0 (C_0: of the baseline mean mu_0). The realised
// shrink of a pair answer runs both effects together, which tests the additivity.
struct PairFit {
  std::string a, b;
  double log_evidence = 0.0;        // log of the likelihood integrated over the uniform prior on [0, 1]^2
  double min_implausibility = 0.0;  // min over (u, v)
  double u_map = 0.0, v_map = 0.0;  // posterior mode on the grid
  double u_low = 0.0, u_high = 0.0, v_low = 0.0, v_high = 0.0;  // 90 % intervals of the marginals
};

// The additive pair emulator of two effects' emulators about the baseline mean mu0 (covariance c0).
std::function<EmulatorPrediction(double, double)> additive_pair(const EmulatorFn& a, const EmulatorFn& b,
                                                                const Eigen::VectorXd& mu0, const Eigen::MatrixXd& c0);

// Evidence of a pair by the two-dimensional trapezoidal rule on points x points grid points,
// the posterior mode, the marginals' 90 % intervals and the minimum implausibility.
PairFit fit_pair(const std::string& a, const std::string& b, const std::function<EmulatorPrediction(double, double)>& emulator,
                 const Observation& obs, std::size_t points = 41);

// Cosine of two signatures (shifts of the feature vector) after whitening by V = L L^T:
// (L^{-1} a) . (L^{-1} b) / (|L^{-1} a| |L^{-1} b|), in [-1, 1].
double whitened_cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::MatrixXd& V);

// Two signatures are collinear when their whitened cosine reaches this value: they then move
// the observables in the same direction within 26 degrees (acos 0.9), which a few replicates
// cannot tell apart.
constexpr double kCollinearCosine = 0.9;

// ---------------------------------------------------------------------------------------------
// "No effect needed": the threshold from held-out baseline seeds
// ---------------------------------------------------------------------------------------------

// The threshold t such that a fraction of at most `false_rate` of the null statistics exceeds
// it: the order statistic k = ceil((m + 1) (1 - false_rate)) of the m null statistics (the
// conformal quantile: P(T_new > t) <= false_rate for exchangeable T). Throws InputError when
// m + 1 < 1 / false_rate (too few held-out sets to reach that rate), saying how many are needed.
double null_threshold(std::vector<double> null_statistics, double false_rate);

// Every n-subset (at most max_sets of them, in lexicographic order) of the rows of H (held-out
// baseline seeds) averaged into one pseudo lab mean: the null data sets of the threshold.
std::vector<Eigen::VectorXd> heldout_means(const Eigen::MatrixXd& H, std::size_t n, std::size_t max_sets);

// ---------------------------------------------------------------------------------------------
// Decision
// ---------------------------------------------------------------------------------------------

struct EffectModel {
  std::string name;
  EmulatorFn emulator;
  // Physical magnitude of a unit position, for reporting (identity if empty).
  std::function<double(double)> from_unit;
};

struct DecisionSettings {
  double implausibility_cutoff = kImplausibilityCutoff;
  double collinear_cosine = kCollinearCosine;
  double no_effect_threshold = 0.0;  // on the statistic T = max_k log Z_k - log Z_0
  double detect_k = 2.0;             // detectable: some observable moves by detect_k replicate sd
  // Where no single effect survives, the pairs of this many effects best by evidence are fitted
  // under the additive model (0: no pairs, and no partners below).
  std::size_t pair_candidates = 4;
  // Where the best effect survives, it is paired with every other effect outside its collinear
  // set (its partners, additive model); the best partner's pair is the answer "a pair" when its
  // log evidence beats the best effect's alone by more than this (e.g. 3: "strong" on the scale
  // of Kass & Raftery 1995, 2 ln B > 6), else the answer stays the best effect. Default: never
  // (docs/diagnosis.md, "The best effect's partner": at 3, the emulators' lack of fit at large
  // shifts made pairs of single effects).
  double pair_threshold = std::numeric_limits<double>::infinity();
};

enum class Answer { one_effect, set, no_effect_needed, not_detectable, no_single_effect, pair };
std::string answer_name(Answer a);

struct Decision {
  Answer answer = Answer::no_effect_needed;
  double cutoff = kImplausibilityCutoff;  // the implausibility cutoff the decision used
  std::vector<EffectFit> fits;    // every effect, ranked by evidence (best first)
  double log_evidence_none = 0.0;  // log N(y; baseline mean, lab_cov + baseline mean covariance)
  double statistic = 0.0;          // T = max_k log Z_k - log Z_0 (log Bayes factor of the best)
  double baseline_implausibility = 0.0;
  std::vector<std::string> survivors;  // effects not ruled out, by evidence
  std::vector<std::string> set;        // the answer's effects (one, a collinear set, or a pair)
  std::vector<PairFit> pairs;          // fitted pairs by evidence: of the best candidates where no single
                                       // effect survives, else of the best survivor and its partners
  std::string partner;                 // the best survivor's best partner not ruled out (empty: none)
  double partner_log_bayes = 0.0;      // log Z(best, partner) - log Z(best)
  std::string text;                    // the verdict in words
};

// Decides from an observation: effects whose min implausibility exceeds the cutoff are ruled
// out; the survivors are ranked by evidence; the statistic T is compared with the threshold of
// "no effect needed"; the survivors whose whitened signature (shift from the baseline at their
// posterior mode) is collinear with the best one form the set. The baseline is an emulator at
// no effect (baseline_mean, baseline_cov: covariance of the baseline ensemble mean). Where the
// data depart from the baseline and every single effect is ruled out, the pairs of the
// s.pair_candidates effects best by evidence are fitted (additive_pair); the best pair that is
// not ruled out by the same cutoff is the answer "a pair" (set: its two effects), else the
// answer stays "no single effect explains it". Where the best effect survives, its pairs with
// every effect outside its collinear set are fitted; the best of them not ruled out names the
// partner, and it is the answer "a pair" when it beats the best alone by s.pair_threshold.
Decision decide(const std::vector<EffectModel>& effects, const Eigen::VectorXd& baseline_mean,
                const Eigen::MatrixXd& baseline_cov, const Observation& obs, const DecisionSettings& s);

// The statistic T alone (for the null threshold).
double attribution_statistic(const std::vector<EffectModel>& effects, const Eigen::VectorXd& baseline_mean,
                             const Eigen::MatrixXd& baseline_cov, const Observation& obs);

// ---------------------------------------------------------------------------------------------
// Detectability
// ---------------------------------------------------------------------------------------------

// Where an effect becomes detectable: from the position of its smallest emulated shift (the
// baseline's own value where the prior holds it, else the weak end of the prior), the nearest
// positions below and above at which some observable's shift from the baseline mean reaches k
// replicate sd, |mu_i(u) - baseline_i| >= k sd_i. Scanned on `points` grid points; a side
// without such a position is nullopt.
struct Detectability {
  double weakest = 0.0;                  // u of the smallest largest-shift
  std::optional<double> below, above;    // nearest detectable positions on either side
  std::string observable_below, observable_above;  // which observable reaches k sd there
};
Detectability smallest_detectable(const EmulatorFn& emulator, const Eigen::VectorXd& baseline_mean,
                                  const Eigen::VectorXd& replicate_sd, double k = 2.0,
                                  const std::vector<std::string>& names = {}, std::size_t points = 401);

// ---------------------------------------------------------------------------------------------
// Whole-curve observables: principal components of resampled curves, whitened by the ensemble
// ---------------------------------------------------------------------------------------------

// Principal components of a seed ensemble of resampled curves (rows: seeds; columns: the curve
// values on a common grid). Each column is standardised by its ensemble sd (floored at
// `floor`, the instrument noise, so that a column that never moves does not blow up); the
// components are the leading eigenvectors of the covariance of the standardised columns and
// the scores are whitened: score_k = e_k^T z / sqrt(lambda_k), unit variance over the ensemble.
struct CurveBasis {
  Eigen::VectorXd mean, scale;  // per column: ensemble mean and standardising sd
  Eigen::MatrixXd components;   // columns: unit eigenvectors e_k, largest lambda first
  Eigen::VectorXd variances;    // lambda_k of the standardised ensemble
  double explained = 0.0;       // sum of the kept lambda over the total
};

// Throws InputError when k exceeds the ensemble size - 1 or the number of columns, or when a
// kept component has no variance.
CurveBasis fit_curve_basis(const Eigen::MatrixXd& X, std::size_t k, const Eigen::VectorXd& floor);

// Whitened scores of one curve x in a basis.
Eigen::VectorXd curve_scores(const CurveBasis& b, const Eigen::VectorXd& x);

// ---------------------------------------------------------------------------------------------
// How far the gap shrinks: predicted by the emulator, realised on S seeds
// ---------------------------------------------------------------------------------------------

// Overall gap of a mean m from the lab data y: sqrt(mean_i ((y_i - m_i) / sd_i)^2), the root
// mean square in replicate sd (the same measure as the grid method's overall discrepancy).
double overall_gap(const Eigen::VectorXd& y, const Eigen::VectorXd& m, const Eigen::VectorXd& sd);

struct ShrinkEstimate {
  double before = 0.0;            // overall gap of the baseline ensemble mean
  double predicted_after = 0.0;   // of the emulated mean at the calibrated magnitude
  double predicted = 0.0;         // before - predicted_after
  double predicted_se = 0.0;      // delta method over the baseline mean's and the emulator's covariance
  double realised = 0.0;          // shrink of the realised mean (common-random-number and bias corrected)
  double realised_after = 0.0;    // before - realised
  double realised_se = 0.0;       // jackknife over the S paired seeds
  std::size_t seeds = 0;          // S
};

// Predicted and realised shrink. baseline_mean and baseline_cov: the noise ensemble's mean and
// the covariance of that mean; predicted: the emulator at the calibrated magnitude. The rows of
// base_rows and effect_rows are the same S seeds without and with the effect (common random
// numbers): the realised mean is baseline_mean + mean(effect_rows - base_rows), the seeds'
// paired shift added to the full ensemble's mean (a control variate; Law, Simulation Modeling
// and Analysis, sec. 11.2). The realised shrink is the jackknife's bias-corrected estimate
// S theta - (S - 1) theta_(.) (Efron & Tibshirani 1993, eq. 10.8; the gap is convex in the mean),
// its standard error the jackknife's, sqrt((S - 1) / S sum_j (theta_(j) - theta_(.))^2) (eq. 11.5).
// Throws InputError with fewer than 2 paired seeds.
ShrinkEstimate shrink_estimate(const Eigen::VectorXd& y, const Eigen::VectorXd& sd, const Eigen::VectorXd& baseline_mean,
                               const Eigen::MatrixXd& baseline_cov, const EmulatorPrediction& predicted,
                               const Eigen::MatrixXd& base_rows, const Eigen::MatrixXd& effect_rows);

}  // namespace analysis
