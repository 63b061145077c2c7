// Statistical building blocks of the ensemble diagnosis (analysis/stochastic.h), each on an
// analytic stochastic model whose answer is known: noise model with shrinkage, the comparison
// covariance, the quadratic emulator and the calibration of its sd, implausibility, Bayesian
// evidence and the posterior interval, the whitened collinearity test, the "no effect needed"
// threshold and its false-attribution rate, the decision between the answers, detectability.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <random>

#include "analysis/stochastic.h"

namespace {
using namespace analysis;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Standard normal distribution function.
double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Draws of N(mu, C) as rows.
MatrixXd draw(std::mt19937_64& g, const VectorXd& mu, const MatrixXd& C, int n) {
  const MatrixXd L = C.llt().matrixL();
  std::normal_distribution<double> z(0.0, 1.0);
  MatrixXd X(n, mu.size());
  for (int k = 0; k < n; ++k) {
    VectorXd e(mu.size());
    for (int i = 0; i < e.size(); ++i) e(i) = z(g);
    X.row(k) = (mu + L * e).transpose();
  }
  return X;
}

MatrixXd known_covariance() {
  // sd 1, 2, 0.5, 3; correlation 0.7 between the first two, -0.4 between the last two.
  VectorXd sd(4);
  sd << 1, 2, 0.5, 3;
  MatrixXd R = MatrixXd::Identity(4, 4);
  R(0, 1) = R(1, 0) = 0.7;
  R(2, 3) = R(3, 2) = -0.4;
  return sd.asDiagonal() * R * sd.asDiagonal();
}

TEST(StochasticNoise, ShrunkCovarianceRecoversAKnownCorrelatedCovariance) {
  std::mt19937_64 g(11);
  const MatrixXd C = known_covariance();
  const NoiseModel m = fit_noise_model(draw(g, VectorXd::Zero(4), C, 400), VectorXd());
  EXPECT_EQ(m.ensemble, 400u);
  // Two of six correlations are large, so the intensity is small: E lambda ~ 6 / (400 * 0.65) ~ 0.02.
  EXPECT_LT(m.shrinkage, 0.1);
  // Each entry within 0.2 sd_i sd_j (about 3.5 standard errors of a covariance of 400 draws).
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      EXPECT_NEAR(m.covariance(i, j), C(i, j), 0.2 * std::sqrt(C(i, i) * C(j, j))) << i << "," << j;
  EXPECT_NEAR(m.mean.norm(), 0.0, 0.5);
}

TEST(StochasticNoise, ShrinksHardAndHelpsWhenTheCorrelationsAreNoise) {
  // Ten independent features from 20 seeds: the sample correlations are pure noise; the
  // intensity goes toward 1 and the shrunk estimate is closer to the truth than the sample one.
  std::mt19937_64 g(12);
  const int p = 10, trials = 30;
  VectorXd sd = VectorXd::LinSpaced(p, 0.5, 5.0);
  const MatrixXd C = sd.array().square().matrix().asDiagonal();
  double lambda_sum = 0, err_shrunk = 0, err_sample = 0;
  for (int t = 0; t < trials; ++t) {
    const MatrixXd X = draw(g, VectorXd::Zero(p), C, 20);
    const NoiseModel m = fit_noise_model(X, VectorXd());
    const MatrixXd Xc = X.rowwise() - X.colwise().mean();
    const MatrixXd S = Xc.transpose() * Xc / 19.0;
    lambda_sum += m.shrinkage;
    err_shrunk += (m.covariance - C).norm();
    err_sample += (S - C).norm();
  }
  EXPECT_GT(lambda_sum / trials, 0.7);
  EXPECT_LT(err_shrunk, 0.9 * err_sample);
}

TEST(StochasticNoise, AnEnsembleBelowTheMinimumIsRefusedSayingHowManyAreNeeded) {
  std::mt19937_64 g(13);
  try {
    fit_noise_model(draw(g, VectorXd::Zero(4), known_covariance(), 19), VectorXd(), kMinNoiseEnsemble, "the noise model at 50 kPa");
    FAIL() << "19 seeds accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "the noise model at 50 kPa needs at least 20 baseline seeds per normal stress, got 19");
  }
}

TEST(StochasticNoise, VarianceFloorAppliesToAConstantFeature) {
  MatrixXd X(25, 2);
  for (int k = 0; k < 25; ++k) X.row(k) << k % 5, 3.0;  // the second feature never moves
  VectorXd floor(2);
  floor << 0.0, 0.1;
  const NoiseModel m = fit_noise_model(X, floor);
  EXPECT_NEAR(m.covariance(1, 1), 0.01, 1e-12);
  EXPECT_NEAR(m.covariance(0, 1), 0.0, 1e-12);
}

TEST(StochasticNoise, HeldoutCalibrationIsOneForARightModelAndShowsAModelTooNarrow) {
  // A noise model of 400 draws of known_covariance, checked on 2000 fresh ones: both ratios
  // near 1 (their sampling sd here is about 0.02-0.03; the model's own estimation error adds a
  // few per cent): within 0.1. The same rows against the model with its covariance halved: twice
  // both. Against a model whose correlations have the wrong sign (-0.7 and +0.4): the
  // per-observable ratio is unchanged, the whole-vector one is tr(R'^-1 R) / 4 =
  // (2 (1 + 0.49) / 0.51 + 2 (1 + 0.16) / 0.84) / 4 = 2.15 (within 0.2): the correlations, not the
  // variances, make it too narrow.
  std::mt19937_64 g(41);
  const VectorXd mu = VectorXd::Constant(4, 5.0);
  const NoiseModel m = fit_noise_model(draw(g, mu, known_covariance(), 400), VectorXd());
  const MatrixXd held = draw(g, mu, known_covariance(), 2000);
  const HeldoutCalibration right = heldout_calibration(m, held);
  EXPECT_EQ(right.rows, 2000u);
  EXPECT_EQ(right.observables, 4u);
  EXPECT_NEAR(right.whole, 1.0, 0.1);
  EXPECT_NEAR(right.marginal, 1.0, 0.1);
  NoiseModel narrow = m;
  narrow.covariance *= 0.5;
  const HeldoutCalibration half = heldout_calibration(narrow, held);
  EXPECT_NEAR(half.whole, 2.0 * right.whole, 1e-9);
  EXPECT_NEAR(half.marginal, 2.0 * right.marginal, 1e-9);
  NoiseModel flipped = m;
  const VectorXd sd = m.covariance.diagonal().cwiseSqrt();
  MatrixXd R = MatrixXd::Identity(4, 4);
  R(0, 1) = R(1, 0) = -0.7;
  R(2, 3) = R(3, 2) = 0.4;
  flipped.covariance = sd.asDiagonal() * R * sd.asDiagonal();
  const HeldoutCalibration wrong = heldout_calibration(flipped, held);
  EXPECT_NEAR(wrong.marginal, right.marginal, 1e-9);
  EXPECT_NEAR(wrong.whole, 2.15, 0.2);
}

TEST(StochasticComparison, CovarianceOfTwoMeansMatchesMonteCarlo) {
  // lab mean of n = 3 replicates minus a simulated mean of S = 6 seeds.
  std::mt19937_64 g(14);
  const MatrixXd lab = known_covariance(), sim = 0.5 * known_covariance() + 0.2 * MatrixXd::Identity(4, 4);
  const MatrixXd emu = 0.01 * MatrixXd::Identity(4, 4);
  const MatrixXd V = comparison_covariance(lab, 3, sim, 6, emu);
  const int trials = 20000;
  MatrixXd D(trials, 4);
  for (int t = 0; t < trials; ++t)
    D.row(t) = draw(g, VectorXd::Zero(4), lab, 3).colwise().mean() - draw(g, VectorXd::Zero(4), sim, 6).colwise().mean();
  const MatrixXd emp = D.transpose() * D / trials + emu;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(emp(i, i), V(i, i), 0.04 * V(i, i)) << i;  // 4 % ~ 3 standard errors
  EXPECT_NEAR(emp(0, 1), V(0, 1), 0.05 * std::sqrt(V(0, 0) * V(1, 1)));
}

// Analytic effect: two features with a quadratic mean and correlated realisation noise.
VectorXd quadratic_mean(double u) {
  VectorXd m(2);
  m << 10 + 4 * u - 3 * u * u, 2 - u + 2 * u * u;
  return m;
}
MatrixXd quadratic_noise() {
  MatrixXd C(2, 2);
  C << 0.25, 0.5 * 0.5 * 0.3, 0.5 * 0.5 * 0.3, 0.09;  // sd 0.5, 0.3, correlation 0.5
  return C;
}

QuadraticEmulator fit_design(std::mt19937_64& g, int seeds) {
  std::vector<double> u;
  MatrixXd Y(5 * seeds, 2);
  int row = 0;
  for (double m : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const MatrixXd X = draw(g, quadratic_mean(m), quadratic_noise(), seeds);
    for (int s = 0; s < seeds; ++s, ++row) u.push_back(m), Y.row(row) = X.row(s);
  }
  return QuadraticEmulator(u, Y, VectorXd());
}

TEST(StochasticEmulator, RecoversAQuadraticMeanAndItsSdIsCalibrated) {
  // 5 magnitudes x 6 seeds; at a random u, the true mean must lie inside the emulator's 90 %
  // interval (mean +- 1.645 sd) in 90 % of the fits. 1500 fits x 2 features: the binomial
  // standard error of the coverage is 0.55 %; the tolerance 2.5 % also covers using the normal
  // quantile where the residual covariance has 27 degrees of freedom (t: 89.4 % expected).
  std::mt19937_64 g(15);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int fits = 1500;
  int inside = 0, total = 0;
  MatrixXd sigma_sum = MatrixXd::Zero(2, 2);
  double z2 = 0, bias = 0;
  for (int t = 0; t < fits; ++t) {
    const QuadraticEmulator e = fit_design(g, 6);
    sigma_sum += e.residual_covariance();
    const double u = U(g);
    const EmulatorPrediction p = e.predict(u);
    const VectorXd truth = quadratic_mean(u);
    for (int i = 0; i < 2; ++i) {
      const double z = std::abs(p.mean(i) - truth(i)) / std::sqrt(p.covariance(i, i));
      inside += z <= 1.6449;
      ++total;
      z2 += z * z;
      bias += i == 0 ? p.mean(i) - truth(i) : 0.0;
    }
  }
  // The lack-of-fit variance max(0, MS_LOF - MS_PE) / Sbar is biased upward when the quadratic
  // is right, which makes the interval a little conservative (92.5 % measured): at least
  // 87.5 %, at most 95 %.
  const double coverage = double(inside) / total;
  EXPECT_GE(coverage, 0.875);
  EXPECT_LE(coverage, 0.95);
  // The residual covariance estimates the realisation covariance (shrinkage pulls the
  // correlation 0.5 a little toward 0).
  const MatrixXd mean_sigma = sigma_sum / fits;
  EXPECT_NEAR(mean_sigma(0, 0), 0.25, 0.02);
  EXPECT_NEAR(mean_sigma(1, 1), 0.09, 0.008);
  EXPECT_NEAR(mean_sigma(0, 1) / 0.15, 0.5, 0.12);
  // The mean itself is recovered without bias (prediction sd of the first feature ~0.16: the
  // mean error of 1500 fits has a standard error ~0.004), and the standardised errors have a
  // root mean square near 1 (0.905 measured: the conservative lack-of-fit term again).
  EXPECT_NEAR(bias / fits, 0.0, 0.015);
  EXPECT_GT(std::sqrt(z2 / total), 0.85);
  EXPECT_LT(std::sqrt(z2 / total), 1.1);
}

TEST(StochasticEmulator, LackOfFitKeepsTheIntervalHonestWhenTheMeanIsNotQuadratic) {
  // A cubic mean 8 u^3 with sd 0.3 at 5 magnitudes x 6 seeds: the best quadratic misses the
  // design means by up to ~0.2 (about the sd of a 6-seed mean, 0.12, or more). Without the
  // lack-of-fit term the 90 % interval covers the truth in 44 % of the fits (measured); with
  // it, >= 85 % is required (98 % measured: conservative).
  std::mt19937_64 g(19);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> z(0.0, 1.0);
  int inside = 0, inside_without = 0;
  const int fits = 1000;
  for (int t = 0; t < fits; ++t) {
    std::vector<double> u;
    MatrixXd Y(30, 1);
    for (int k = 0; k < 30; ++k) {
      u.push_back(0.25 * (k / 6));
      Y(k, 0) = 8 * std::pow(u.back(), 3) + 0.3 * z(g);
    }
    const QuadraticEmulator e(u, Y, VectorXd());
    const double x = U(g);
    const EmulatorPrediction p = e.predict(x);
    const double err = std::abs(p.mean(0) - 8 * x * x * x);
    inside += err <= 1.6449 * std::sqrt(p.covariance(0, 0));
    inside_without += err <= 1.6449 * std::sqrt(p.covariance(0, 0) - e.lack_of_fit()(0));
  }
  EXPECT_GE(double(inside) / fits, 0.85);
  EXPECT_LT(double(inside_without) / fits, double(inside) / fits);
}

// Common random numbers: 5 magnitudes x 6 seeds whose runs share a specimen, y = f(u) + a_s +
// e with the specimen's offset a_s (sd 0.4) common to its 5 runs and e (sd 0.2) drawn per run.
// The fitted mean carries the six specimens' mean offset (sd 0.4 / sqrt 6 = 0.16) at every u;
// taken as 30 independent runs the emulator states a prediction sd of about
// sqrt(0.2 (0.16 + 0.04)) = 0.14 at the centre (h ~ 0.1) and less away from it.
struct BlockedDesign {
  std::vector<double> u;
  std::vector<std::size_t> seed;
  MatrixXd Y;
};
BlockedDesign blocked_design(std::mt19937_64& g, double (*f)(double), double sd_specimen, double sd_run) {
  std::normal_distribution<double> z(0.0, 1.0);
  BlockedDesign d;
  d.Y.resize(30, 1);
  std::vector<double> a(6);
  for (double& x : a) x = sd_specimen * z(g);
  for (int k = 0; k < 30; ++k) {
    d.u.push_back(0.25 * (k / 6));
    d.seed.push_back(static_cast<std::size_t>(k % 6));
    d.Y(k, 0) = f(d.u.back()) + a[static_cast<std::size_t>(k % 6)] + sd_run * z(g);
  }
  return d;
}
double blocked_quadratic(double u) { return 1.0 + 2.0 * u - u * u; }
double blocked_cubic(double u) { return 8.0 * u * u * u; }

// 1000 designs of blocked_design, each emulated plain and with the seeds as blocks, the truth
// f at a random u against each one's 90 % interval; the blocked offset and run variances and
// both lack-of-fit terms averaged over the designs.
struct BlockedFits {
  double inside = 0.0, inside_plain = 0.0;  // fractions of the designs
  double block_var = 0.0, run_var = 0.0, lof = 0.0, lof_plain = 0.0;
};
BlockedFits blocked_fits(std::uint64_t seed, double (*f)(double), double sd_specimen, double sd_run) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int fits = 1000;
  BlockedFits r;
  for (int t = 0; t < fits; ++t) {
    const BlockedDesign d = blocked_design(g, f, sd_specimen, sd_run);
    const QuadraticEmulator plain(d.u, d.Y, VectorXd()), blocked(d.u, d.Y, VectorXd(), "an emulator", d.seed);
    const double x = U(g), truth = f(x);
    const EmulatorPrediction p = plain.predict(x), q = blocked.predict(x);
    EXPECT_NEAR(p.mean(0), q.mean(0), 1e-12);  // the same least-squares mean
    r.inside_plain += (std::abs(p.mean(0) - truth) <= 1.6449 * std::sqrt(p.covariance(0, 0))) / double(fits);
    r.inside += (std::abs(q.mean(0) - truth) <= 1.6449 * std::sqrt(q.covariance(0, 0))) / double(fits);
    r.block_var += blocked.block_covariance()(0, 0) / fits;
    r.run_var += blocked.residual_covariance()(0, 0) / fits;
    r.lof += blocked.lack_of_fit()(0) / fits;
    r.lof_plain += plain.lack_of_fit()(0) / fits;
  }
  return r;
}

TEST(StochasticEmulator, SeedBlocksKeepTheIntervalHonestWhenTheDesignSharesItsSpecimens) {
  // The truth at a random u against the 90 % interval: without blocks the stated sd misses the
  // specimens' common offset and covers about 72 % (measured); with the seeds as blocks about
  // 86 % (the offsets' variance comes from 6 seeds, 5 degrees of freedom, against a normal
  // quantile: a t quantile would give 90 %). Required: plain below 80 %, blocked 82-95 % and at
  // least 8 points above plain (the binomial sd of each is about 1.2 points). The blocked offset
  // covariance recovers 0.4^2 = 0.16 on average (shrinkage on 6 seed means and the subtraction
  // of Sigma_e / 5: within 15 %), the within-seed one 0.2^2 = 0.04.
  const BlockedFits r = blocked_fits(23, blocked_quadratic, 0.4, 0.2);
  EXPECT_LT(r.inside_plain, 0.80);
  EXPECT_GE(r.inside, 0.82);
  EXPECT_LE(r.inside, 0.95);
  EXPECT_GE(r.inside - r.inside_plain, 0.08 - 1e-9);
  EXPECT_NEAR(r.block_var, 0.16, 0.15 * 0.16);
  EXPECT_NEAR(r.run_var, 0.04, 0.15 * 0.04);
}

TEST(StochasticEmulator, SeedBlocksSeeALackOfFitThatTheSpecimensHideFromThePureError) {
  // The cubic 8 u^3 with the specimens' offsets: across seeds at one magnitude the runs scatter
  // by sqrt(0.4^2 + 0.1^2) = 0.41, so the plain pure error holds the offsets' variance 0.16 and
  // the plain lack of fit, (MS_LOF - MS_PE) / 6, is short of the blocked one by 0.16 / 6 = 0.027
  // on average (the magnitude means are alike in both: the offsets fall into the intercept).
  // With blocks the interval covers >= 85 % of 1000 truths (about 98 %, plain about 94 %), and
  // more than without.
  const BlockedFits r = blocked_fits(29, blocked_cubic, 0.4, 0.1);
  EXPECT_GE(r.inside, 0.85);
  EXPECT_GT(r.inside, r.inside_plain);
  EXPECT_NEAR(r.lof - r.lof_plain, 0.16 / 6, 0.3 * 0.16 / 6);
}

TEST(StochasticEmulator, SeedBlocksOfTheWrongLengthAreRefused) {
  std::mt19937_64 g(31);
  const BlockedDesign d = blocked_design(g, blocked_quadratic, 0.4, 0.2);
  std::vector<std::size_t> short_seeds(d.seed.begin(), d.seed.end() - 1);
  EXPECT_THROW(QuadraticEmulator(d.u, d.Y, VectorXd(), "an emulator", short_seeds), InputError);
}

// A tilt-like feature: at the baseline it sits at its floor (sd 1), an effect moves it by
// 40 u^2 sd and widens its scatter to sd exp(2.5 u) (12.2 at u = 1: the cap tilts by a
// different amount in each specimen); a second feature moves by 40 u with sd 1 throughout, so
// that it pins the magnitude.
double wide_mean(double u) { return 40 * u * u; }
double wide_sd(double u) { return std::exp(2.5 * u); }

QuadraticEmulator wide_design(std::mt19937_64& g, const std::vector<double>& mags, int seeds) {
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<double> u;
  MatrixXd Y(static_cast<int>(mags.size()) * seeds, 2);
  int row = 0;
  for (double m : mags)
    for (int s = 0; s < seeds; ++s, ++row) {
      u.push_back(m);
      Y(row, 0) = wide_mean(m) + wide_sd(m) * z(g);
      Y(row, 1) = 40 * m + z(g);
    }
  return QuadraticEmulator(u, Y, VectorXd::Constant(2, 1.0));
}

TEST(StochasticEmulator, RealisationSdFollowsAScatterThatGrowsWithTheMagnitude) {
  // 7 magnitudes x 6 seeds; the fitted sd at u against exp(2.5 u), averaged over 200 fits (the
  // log of a 6-seed sample sd is biased low by about 0.1 and scatters by about 0.3; the
  // quadratic through 7 of them averages that down): within 15 % at u = 0.5 and 1, 25 % at
  // u = 0 (where the floor 1 is the true sd and lifts the smaller sample sd to it); the
  // constant-sd feature near 1 (floored at 1, so from above).
  std::mt19937_64 g(23);
  const std::vector<double> mags{0, 1.0 / 6, 2.0 / 6, 0.5, 4.0 / 6, 5.0 / 6, 1};
  VectorXd sum = VectorXd::Zero(3), flat = VectorXd::Zero(3);
  const int fits = 200;
  for (int t = 0; t < fits; ++t) {
    const QuadraticEmulator e = wide_design(g, mags, 6);
    for (int k = 0; k < 3; ++k) {
      const VectorXd sd = e.realisation_sd(0.5 * k);
      ASSERT_EQ(sd.size(), 2);
      sum(k) += sd(0) / fits;
      flat(k) += sd(1) / fits;
    }
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sum(k) / wide_sd(0.5 * k), 1.0, k == 0 ? 0.25 : 0.15) << "u = " << 0.5 * k;
    EXPECT_NEAR(flat(k), 1.0, 0.25) << "u = " << 0.5 * k;
    EXPECT_GE(flat(k), 1.0);
  }
  // Fewer than 5 magnitudes with 2 or more seeds: not fitted.
  std::vector<double> u{0, 0.25, 0.5, 0.75, 1, 1};
  MatrixXd Y = MatrixXd::Random(6, 2);
  EXPECT_EQ(QuadraticEmulator(u, Y, VectorXd()).realisation_sd(0.5).size(), 0);
}

TEST(StochasticEmulator, TheWiderScatterOfAnEffectKeepsItsTruthPlausible) {
  // Lab means of 3 replicates drawn from the effect at u = 0.8 (sd 7.4 there, against the
  // baseline's 1). Compared with the baseline's scatter alone (lab covariance Sigma0 / 3), the
  // true effect is ruled out (min implausibility > 3) in 10 % of 400 draws (measured; at least
  // 6 % required, which shows the failure the term is for); with scatter_excess in at most 2 %
  // (0.25 % measured), and its 90 % interval holds the truth in at least 82 % (89 % measured).
  std::mt19937_64 g(29);
  std::normal_distribution<double> z(0.0, 1.0);
  const std::vector<double> mags{0, 1.0 / 6, 2.0 / 6, 0.5, 4.0 / 6, 5.0 / 6, 1};
  const MatrixXd sigma0 = MatrixXd::Identity(2, 2);
  const std::size_t n = 3;
  const double truth = 0.8;
  int ruled_out = 0, ruled_out_without = 0, inside = 0;
  const int draws = 400;
  for (int t = 0; t < draws; ++t) {
    const QuadraticEmulator e = wide_design(g, mags, 6);
    VectorXd y = VectorXd::Zero(2);
    for (std::size_t r = 0; r < n; ++r) {
      y(0) += (wide_mean(truth) + wide_sd(truth) * z(g)) / n;
      y(1) += (40 * truth + z(g)) / n;
    }
    const Observation obs{y, sigma0 / double(n)};
    const EmulatorFn with = [&](double u) {
      EmulatorPrediction p = e.predict(u);
      p.covariance += scatter_excess(sigma0, e.realisation_sd(u), n);
      return p;
    };
    const EmulatorFn without = [&](double u) { return e.predict(u); };
    const EffectFit f = fit_effect("wide", with, obs, 201);
    ruled_out += f.min_implausibility > kImplausibilityCutoff;
    ruled_out_without += fit_effect("wide", without, obs, 201).min_implausibility > kImplausibilityCutoff;
    inside += f.u_low <= truth && truth <= f.u_high;
  }
  EXPECT_GE(double(ruled_out_without) / draws, 0.06);
  EXPECT_LE(double(ruled_out) / draws, 0.02);
  EXPECT_GE(double(inside) / draws, 0.82);
}

TEST(StochasticEmulator, ScatterExcessKnownValues) {
  // sd0 = (1, 2), correlation 0.5; sd_u = (3, 1): D = diag(3, 1) (a narrower scatter is not
  // used); (D S D - S) / n with n = 2.
  MatrixXd S(2, 2);
  S << 1, 1, 1, 4;
  VectorXd sd(2);
  sd << 3, 1;
  const MatrixXd E = scatter_excess(S, sd, 2);
  EXPECT_NEAR(E(0, 0), (9 - 1) / 2.0, 1e-12);
  EXPECT_NEAR(E(0, 1), (3 - 1) / 2.0, 1e-12);
  EXPECT_NEAR(E(1, 0), (3 - 1) / 2.0, 1e-12);
  EXPECT_NEAR(E(1, 1), 0.0, 1e-12);
  EXPECT_EQ(scatter_excess(S, VectorXd(), 2).norm(), 0.0);
  EXPECT_EQ(scatter_excess(S, sd, 0).norm(), 0.0);
}

TEST(StochasticEmulator, FewerThanFiveMagnitudesAreRefused) {
  MatrixXd Y = MatrixXd::Random(8, 2);
  try {
    QuadraticEmulator({0, 0, 0.3, 0.3, 0.6, 0.6, 1, 1}, Y, VectorXd(), "emulator of ring_friction");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "emulator of ring_friction needs runs at 5 or more distinct magnitudes, got 4");
  }
}

// Emulator of a known mean function with a constant covariance.
EmulatorFn known(std::function<VectorXd(double)> f, MatrixXd c) {
  return [f, c](double u) { return EmulatorPrediction{f(u), c}; };
}

TEST(StochasticImplausibility, KnownValuesAndRulingOut) {
  VectorXd y(2), mu(2);
  y << 5, 1;
  mu << 2, 1.5;
  EXPECT_NEAR(implausibility(y, mu, MatrixXd::Identity(2, 2)), 3.0, 1e-12);
  MatrixXd V = MatrixXd::Identity(2, 2);
  V(0, 0) = 4;  // sd 2 on the first: |3| / 2 = 1.5, |0.5| / 1
  EXPECT_NEAR(implausibility(y, mu, V), 1.5, 1e-12);
  // An effect that moves only the first feature cannot reach data moved 6 sd in the second.
  Observation obs{VectorXd::Zero(2), MatrixXd::Identity(2, 2)};
  obs.y(1) = 6;
  const auto first = known([](double u) { VectorXd m(2); m << 5 * u, 0; return m; }, MatrixXd::Zero(2, 2));
  const auto second = known([](double u) { VectorXd m(2); m << 0, 8 * u; return m; }, MatrixXd::Zero(2, 2));
  EXPECT_NEAR(fit_effect("first", first, obs).min_implausibility, 6.0, 1e-9);
  EXPECT_NEAR(fit_effect("second", second, obs).min_implausibility, 0.0, 0.02);  // u = 0.75 on the grid
}

TEST(StochasticImplausibility, ChiSquaredQuantileOfOneDegreeOfFreedomMatchesTables) {
  // Tabulated quantiles of chi-squared with 1 degree of freedom (e.g. Abramowitz & Stegun,
  // Table 26.8): 2.705543 at 0.90, 3.841459 at 0.95, 6.634897 at 0.99.
  EXPECT_NEAR(chi2_one_quantile(0.90), 2.705543, 1e-6);
  EXPECT_NEAR(chi2_one_quantile(0.95), 3.841459, 1e-6);
  EXPECT_NEAR(chi2_one_quantile(0.99), 6.634897, 1e-6);
  EXPECT_THROW(chi2_one_quantile(1.0), InputError);
}

TEST(StochasticImplausibility, CutoffForTheLargestOfManyObservablesKeepsTheThreeSigmaRate) {
  // Known values of Sidak's cutoff: (erf(c / sqrt 2))^p = erf(3 / sqrt 2).
  EXPECT_DOUBLE_EQ(implausibility_cutoff(1), 3.0);
  for (std::size_t p : {2u, 20u, 80u}) {
    const double c = implausibility_cutoff(p);
    EXPECT_NEAR(std::pow(std::erf(c / std::sqrt(2.0)), double(p)), std::erf(3.0 / std::sqrt(2.0)), 1e-10) << p;
  }
  EXPECT_NEAR(implausibility_cutoff(20), 3.82, 0.01);
  EXPECT_NEAR(implausibility_cutoff(80), 4.15, 0.01);
  // Data drawn at the truth over 80 independent observables (sd 1): with the cutoff 3 on their
  // largest implausibility the truth is ruled out in 1 - 0.9973^80 = 19.5 % of 20,000 data
  // sets; with implausibility_cutoff(80) in 0.27 % (the one-observable rate). Tolerances about
  // 4 binomial standard errors (0.28 % and 0.15 %).
  std::mt19937_64 g(31);
  std::normal_distribution<double> z(0.0, 1.0);
  const int sets = 20000, p = 80;
  const double c = implausibility_cutoff(p);
  int out3 = 0, out_c = 0;
  for (int t = 0; t < sets; ++t) {
    VectorXd y(p);
    for (int i = 0; i < p; ++i) y(i) = z(g);
    const double I = implausibility(y, VectorXd::Zero(p), MatrixXd::Identity(p, p));
    out3 += I > 3.0;
    out_c += I > c;
  }
  EXPECT_NEAR(double(out3) / sets, 1.0 - std::pow(std::erf(3.0 / std::sqrt(2.0)), 80.0), 0.012);
  EXPECT_NEAR(double(out_c) / sets, 0.0027, 0.0015);
}

TEST(StochasticEvidence, MatchesTheClosedFormOfALinearGaussianModel) {
  // mu(u) = a + b u, variance s^2, uniform prior on [0, 1]:
  //   Z = [Phi((a + b - y) / s) - Phi((a - y) / s)] / b,
  // posterior of u: normal with mean (y - a) / b and sd s / b, truncated to [0, 1].
  const double a = 1, b = 4, s = 0.8, y = 3.2;
  Observation obs{VectorXd::Constant(1, y), MatrixXd::Constant(1, 1, s * s)};
  const auto lin = known([&](double u) { return VectorXd::Constant(1, a + b * u); }, MatrixXd::Zero(1, 1));
  const EffectFit f = fit_effect("lin", lin, obs, 2001);
  const double z = (Phi((a + b - y) / s) - Phi((a - y) / s)) / b;
  EXPECT_NEAR(f.log_evidence, std::log(z), 1e-5);
  const double m = (y - a) / b, sd = s / b;
  const double lo = Phi((0 - m) / sd), hi = Phi((1 - m) / sd);
  auto q = [&](double p) {  // quantile of the truncated normal by bisection
    double l = 0, h = 1;
    for (int i = 0; i < 80; ++i) {
      const double x = 0.5 * (l + h);
      ((Phi((x - m) / sd) - lo) / (hi - lo) < p ? l : h) = x;
    }
    return 0.5 * (l + h);
  };
  EXPECT_NEAR(f.u_low, q(0.05), 1e-3);
  EXPECT_NEAR(f.u_high, q(0.95), 1e-3);
  EXPECT_NEAR(f.u_map, m, 1e-3);
}

// A pair under the additive model: two linear effects on two independent observables,
// mu(u, v) = (a u, b v), variance s^2 each, uniform prior on the unit square. The evidence is the
// product of two one-dimensional closed forms, Z = prod_i [Phi((c_i - y_i) / s) - Phi(-y_i / s)] / c_i,
// and the marginal of u is the normal (y_1 / a, s / a) truncated to [0, 1].
TEST(StochasticPair, EvidenceAndIntervalsMatchTheClosedFormOfAnAdditiveLinearPair) {
  const double a = 4, b = 6, s = 0.3;
  VectorXd y(2);
  y << 1.6, 4.2;  // u = 0.4, v = 0.7
  const auto ea = known([&](double u) { VectorXd m(2); m << a * u, 0; return m; }, MatrixXd::Zero(2, 2));
  const auto eb = known([&](double v) { VectorXd m(2); m << 0, b * v; return m; }, MatrixXd::Zero(2, 2));
  const auto pair = additive_pair(ea, eb, VectorXd::Zero(2), MatrixXd::Zero(2, 2));
  // The additive model: the sum of the two shifts, the sum of the covariances.
  EXPECT_NEAR(pair(0.5, 0.5).mean(0), 2.0, 1e-12);
  EXPECT_NEAR(pair(0.5, 0.5).mean(1), 3.0, 1e-12);
  const Observation obs{y, s * s * MatrixXd::Identity(2, 2)};
  const PairFit f = fit_pair("a", "b", pair, obs, 201);
  const double za = (Phi((a - y(0)) / s) - Phi(-y(0) / s)) / a, zb = (Phi((b - y(1)) / s) - Phi(-y(1) / s)) / b;
  EXPECT_NEAR(f.log_evidence, std::log(za * zb), 2e-3);
  EXPECT_NEAR(f.u_map, 0.4, 0.005);
  EXPECT_NEAR(f.v_map, 0.7, 0.005);
  // Interval of the marginal: 0.4 -+ 1.645 s / a (the truncation is 5 sd away); grid 0.005.
  EXPECT_NEAR(f.u_low, 0.4 - 1.645 * s / a, 0.006);
  EXPECT_NEAR(f.u_high, 0.4 + 1.645 * s / a, 0.006);
  EXPECT_NEAR(f.v_low, 0.7 - 1.645 * s / b, 0.006);
  EXPECT_NEAR(f.v_high, 0.7 + 1.645 * s / b, 0.006);
  EXPECT_LT(f.min_implausibility, 0.2);
}

// Two features, a nonlinear effect, correlated noise: the case for coverage and ranking.
VectorXd curved(double u) {
  VectorXd m(2);
  m << 6 * u * u, 3 * std::sin(2 * u);
  return m;
}

TEST(StochasticEvidence, NinetyPercentIntervalCoversTheTruthDrawnFromThePrior) {
  // Bayesian calibration: with the truth drawn from the prior and data from the model, the
  // 90 % posterior interval holds it in 90 % of draws (1000 draws: standard error 0.95 %).
  std::mt19937_64 g(16);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const MatrixXd V = 0.5 * quadratic_noise();
  const auto eff = known(curved, 0.1 * V);
  int inside = 0;
  const int draws = 1000;
  for (int t = 0; t < draws; ++t) {
    const double u = U(g);
    // Data: the emulated mean's own error (0.1 V) plus the lab mean's (V).
    const Observation obs{draw(g, curved(u), 1.1 * V, 1).row(0).transpose(), V};
    const EffectFit f = fit_effect("curved", eff, obs, 201);
    inside += f.u_low <= u && u <= f.u_high;
  }
  EXPECT_NEAR(double(inside) / draws, 0.90, 0.03);
}

// Library of the decision tests: baseline 0, replicate sd 1 on four observables; plate and
// ring friction move the first two almost alike (collinear); tilt moves the fourth only,
// quadratically; n = 3 replicates.
struct Library {
  std::vector<EffectModel> effects;
  VectorXd mu0 = VectorXd::Zero(4);
  MatrixXd c0 = 0.05 * MatrixXd::Identity(4, 4);  // baseline mean from 20 seeds: 1 / 20
  MatrixXd lab = MatrixXd::Identity(4, 4) / 3.0;
  Library() {
    const MatrixXd ce = 0.02 * MatrixXd::Identity(4, 4);
    auto lin = [](double a, double b, double c, double d) {
      return [=](double u) { VectorXd m(4); m << a * u, b * u, c * u, d * u; return m; };
    };
    effects.push_back({"plate", known(lin(4, 4, 0, 0), ce), {}});
    effects.push_back({"ring", known(lin(4.4, 3.6, 0.4, 0), ce), {}});
    effects.push_back({"tilt", known([](double u) { VectorXd m = VectorXd::Zero(4); m(3) = 5 * u * u; return m; }, ce),
                       [](double u) { return 10 * u; }});
  }
  Observation data(std::mt19937_64& g, const VectorXd& truth) const {
    return {draw(g, truth, lab + c0, 1).row(0).transpose(), lab};
  }
};

TEST(StochasticCollinearity, WhitenedCosineKnownValues) {
  VectorXd a(2), b(2);
  a << 1, 0;
  b << 0, 1;
  EXPECT_NEAR(whitened_cosine(a, b, MatrixXd::Identity(2, 2)), 0.0, 1e-12);
  EXPECT_NEAR(whitened_cosine(a, 2 * a, MatrixXd::Identity(2, 2)), 1.0, 1e-12);
  // Correlated noise: a^T V^-1 b / sqrt(a^T V^-1 a b^T V^-1 b) = -rho for unit vectors.
  MatrixXd V(2, 2);
  V << 1, 0.6, 0.6, 1;
  EXPECT_NEAR(whitened_cosine(a, b, V), -0.6, 1e-12);
  // The library: plate and ring collinear, tilt not.
  const Library L;
  const VectorXd p = L.effects[0].emulator(1).mean, r = L.effects[1].emulator(1).mean, t = L.effects[2].emulator(1).mean;
  EXPECT_GT(whitened_cosine(p, r, L.lab + L.c0), kCollinearCosine);
  EXPECT_NEAR(whitened_cosine(p, t, L.lab + L.c0), 0.0, 1e-12);
}

TEST(StochasticThreshold, OrderStatisticAndTooFewSets) {
  std::vector<double> t(99);
  for (int i = 0; i < 99; ++i) t[i] = 98 - i;  // 0 .. 98, unsorted
  EXPECT_EQ(null_threshold(t, 0.05), 94.0);    // k = ceil(100 * 0.95) = 95
  try {
    null_threshold(std::vector<double>(10, 1.0), 0.05);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "the no-effect threshold at a false-attribution rate of 5 % needs at least 19 held-out data sets, got 10");
  }
  MatrixXd H(5, 1);
  H << 0, 1, 2, 3, 4;
  const auto m = heldout_means(H, 3, 100);
  ASSERT_EQ(m.size(), 10u);  // C(5, 3)
  EXPECT_NEAR(m.front()(0), 1.0, 1e-12);
  EXPECT_NEAR(m.back()(0), 3.0, 1e-12);
  EXPECT_EQ(heldout_means(H, 3, 4).size(), 4u);
}

TEST(StochasticThreshold, HeldOutThresholdGivesTheStatedFalseAttributionRate) {
  // Threshold from 399 null data sets at 5 %; on 2000 fresh null data sets the statistic
  // exceeds it in 5 % (conformal bound: at most 5 % + 1/400; binomial standard error 0.5 %).
  std::mt19937_64 g(17);
  const Library L;
  std::vector<double> null;
  for (int k = 0; k < 399; ++k) null.push_back(attribution_statistic(L.effects, L.mu0, L.c0, L.data(g, L.mu0)));
  const double thr = null_threshold(null, 0.05);
  int attributed = 0;
  const int fresh = 2000;
  for (int k = 0; k < fresh; ++k) attributed += attribution_statistic(L.effects, L.mu0, L.c0, L.data(g, L.mu0)) >= thr;
  EXPECT_NEAR(double(attributed) / fresh, 0.05, 0.02);
}

// Decision settings with the 5 % no-effect threshold of 999 null data sets of the library.
DecisionSettings five_percent_settings(const Library& L, std::mt19937_64& g) {
  std::vector<double> null;
  for (int k = 0; k < 999; ++k) null.push_back(attribution_statistic(L.effects, L.mu0, L.c0, L.data(g, L.mu0)));
  DecisionSettings s;
  s.no_effect_threshold = null_threshold(null, 0.05);
  return s;
}

TEST(StochasticDecision, TheFourAnswersOnTheAnalyticLibrary) {
  std::mt19937_64 g(18);
  const Library L;
  DecisionSettings s = five_percent_settings(L, g);
  // No effect: "no effect needed" or "not detectable", not an attribution, in 95 % of 200
  // draws (the threshold's rate; standard error 1.5 %, so at least 90 % is required).
  int none_ok = 0;
  for (int k = 0; k < 200; ++k) {
    const Decision d0 = decide(L.effects, L.mu0, L.c0, L.data(g, L.mu0), s);
    none_ok += d0.answer == Answer::no_effect_needed || d0.answer == Answer::not_detectable;
  }
  EXPECT_GE(none_ok, 180);
  const int draws = 40;
  int tilt_ok = 0, tilt_covered = 0, set_ok = 0, unexplained_ok = 0;
  for (int k = 0; k < draws; ++k) {
    // Tilt at u = 0.8 (magnitude 8): 3.2 sd on one observable, 5.5 sd of the lab mean.
    const Decision dt = decide(L.effects, L.mu0, L.c0, L.data(g, L.effects[2].emulator(0.8).mean), s);
    if (dt.answer == Answer::one_effect && dt.set == std::vector<std::string>{"tilt"}) {
      ++tilt_ok;
      tilt_covered += dt.fits.front().u_low <= 0.8 && 0.8 <= dt.fits.front().u_high;
    }
    // Plate at u = 0.7: a set holding plate and ring.
    const Decision dp = decide(L.effects, L.mu0, L.c0, L.data(g, L.effects[0].emulator(0.7).mean), s);
    set_ok += dp.answer == Answer::set && dp.set.size() == 2;
    // A shift no effect makes (the third observable down by 6 sd, the fourth up by 4).
    VectorXd odd = L.mu0;
    odd(2) = -6, odd(3) = 4;
    const Decision du = decide(L.effects, L.mu0, L.c0, L.data(g, odd), s);
    unexplained_ok += du.answer == Answer::no_single_effect;
  }
  EXPECT_GE(tilt_ok, 38);
  EXPECT_GE(tilt_covered, 32);  // 90 % interval: expected ~36 of 40
  EXPECT_GE(set_ok, 38);
  EXPECT_GE(unexplained_ok, 38);
  // The text of a set answer names its members.
  const Decision dp = decide(L.effects, L.mu0, L.c0, {L.effects[0].emulator(0.7).mean, L.lab}, s);
  EXPECT_EQ(dp.answer, Answer::set);
  EXPECT_NE(dp.text.find("One of: plate, ring"), std::string::npos) << dp.text;
}

// Where two effects act together (tilt and plate on the analytic library), no single effect
// explains the data and the pair is the answer; a shift that no pair makes stays unexplained.
TEST(StochasticPair, APairIsAnsweredOnlyWhereNoSingleEffectSurvives) {
  std::mt19937_64 g(29);
  const Library L;
  DecisionSettings s = five_percent_settings(L, g);
  int pair_ok = 0, covered = 0, single_stays = 0;
  const int draws = 40;
  for (int k = 0; k < draws; ++k) {
    // Plate at u = 0.6 and tilt at u = 0.9: 2.4 + 2.4 sd and 4 sd of one specimen.
    const VectorXd truth = L.effects[0].emulator(0.6).mean + L.effects[2].emulator(0.9).mean - L.mu0;
    const Decision d = decide(L.effects, L.mu0, L.c0, L.data(g, truth), s);
    // Plate and ring are collinear: either of them with tilt is the pair.
    const bool tilt_in = std::find(d.set.begin(), d.set.end(), "tilt") != d.set.end();
    if (d.answer == Answer::pair && tilt_in) {
      ++pair_ok;
      const PairFit& p = d.pairs.front();
      const bool tilt_first = p.a == "tilt";
      const double lo = tilt_first ? p.u_low : p.v_low, hi = tilt_first ? p.u_high : p.v_high;
      covered += lo <= 0.9 && 0.9 <= hi;
    }
    // A single effect alone is still answered as one (its partners are fitted, none is needed).
    const Decision dt = decide(L.effects, L.mu0, L.c0, L.data(g, L.effects[2].emulator(0.8).mean), s);
    single_stays += dt.answer == Answer::one_effect;
  }
  EXPECT_GE(pair_ok, 36);
  EXPECT_GE(covered, 30);  // the tilt's 90 % interval, ~36 of 40 expected
  EXPECT_GE(single_stays, 38);
  // The answer's text names both and says the model.
  const VectorXd truth = L.effects[0].emulator(0.6).mean + L.effects[2].emulator(0.9).mean - L.mu0;
  const Decision d = decide(L.effects, L.mu0, L.c0, {truth, L.lab}, s);
  ASSERT_EQ(d.answer, Answer::pair) << d.text;
  EXPECT_NE(d.text.find("A pair explains it"), std::string::npos) << d.text;
  EXPECT_NE(d.text.find("additive model"), std::string::npos) << d.text;
  // No pairs: the answer stays "no single effect explains it".
  s.pair_candidates = 0;
  EXPECT_EQ(decide(L.effects, L.mu0, L.c0, {truth, L.lab}, s).answer, Answer::no_single_effect);
}

// A pair with a dominant member: tilt at u = 1 (8.4 sd of the lab mean on the fourth
// observable) and plate at u = 0.4 (2.7 sd on the first two). The tilt alone survives the
// cutoff, so the second effect must come from the tilt's partners: the best partner is plate or
// ring (collinear, either is right), and the pair beats the tilt alone by more than the pair
// threshold (expected log Bayes factor about 5; the pair answer in most draws). The tilt alone
// (u = 0.8) and the plate alone (u = 0.7, the set of plate and ring) gain nothing from a second
// effect and keep their answers: a false pair in at most 2 of 40 (the threshold of 3 is passed
// by chance with probability about e^-3 under the single effect).
TEST(StochasticPair, TheBestEffectsPartnerNamesTheWeakMemberOfAPair) {
  std::mt19937_64 g(41);
  const Library L;
  DecisionSettings s = five_percent_settings(L, g);
  EXPECT_EQ(s.pair_threshold, std::numeric_limits<double>::infinity());  // default: never
  s.pair_threshold = 3.0;
  const int draws = 40;
  int top2_ok = 0, pair_answered = 0, tilt_alone = 0, plate_alone = 0;
  auto has = [](const std::vector<std::string>& v, const std::string& n) { return std::find(v.begin(), v.end(), n) != v.end(); };
  for (int k = 0; k < draws; ++k) {
    const VectorXd truth = L.effects[0].emulator(0.4).mean + L.effects[2].emulator(1.0).mean - L.mu0;
    const Decision d = decide(L.effects, L.mu0, L.c0, L.data(g, truth), s);
    const std::vector<std::string> top2 =
        d.answer == Answer::pair ? d.set : std::vector<std::string>{d.set.empty() ? "" : d.set.front(), d.partner};
    top2_ok += has(top2, "tilt") && (has(top2, "plate") || has(top2, "ring"));
    pair_answered += d.answer == Answer::pair && has(d.set, "tilt");
    const Decision dt = decide(L.effects, L.mu0, L.c0, L.data(g, L.effects[2].emulator(0.8).mean), s);
    tilt_alone += dt.answer == Answer::one_effect && dt.set == std::vector<std::string>{"tilt"};
    const Decision dp = decide(L.effects, L.mu0, L.c0, L.data(g, L.effects[0].emulator(0.7).mean), s);
    plate_alone += dp.answer == Answer::set;
  }
  EXPECT_GE(top2_ok, 36);
  EXPECT_GE(pair_answered, 28);
  EXPECT_GE(tilt_alone, 38);
  EXPECT_GE(plate_alone, 38);
  // On the exact means: the partner and the words of both answers.
  const VectorXd truth = L.effects[0].emulator(0.4).mean + L.effects[2].emulator(1.0).mean - L.mu0;
  const Decision d = decide(L.effects, L.mu0, L.c0, {truth, L.lab}, s);
  ASSERT_EQ(d.answer, Answer::pair) << d.text;
  EXPECT_EQ(d.set.front(), "tilt");
  EXPECT_GT(d.partner_log_bayes, s.pair_threshold);
  EXPECT_NE(d.text.find("the pair beats tilt alone by a log Bayes factor of"), std::string::npos) << d.text;
  DecisionSettings never = s;
  never.pair_threshold = std::numeric_limits<double>::infinity();
  const Decision dn = decide(L.effects, L.mu0, L.c0, {truth, L.lab}, never);
  EXPECT_EQ(dn.answer, Answer::one_effect) << dn.text;
  EXPECT_EQ(dn.partner, d.partner);
  EXPECT_NE(dn.text.find("Best second effect: " + d.partner), std::string::npos) << dn.text;
}

TEST(StochasticDetectability, SmallestMagnitudeOfAQuadraticShift) {
  // mu_0(u) = c u^2 with sd 1: detectable (2 sd) from u = sqrt(2 / c).
  const VectorXd sd = VectorXd::Ones(2);
  const auto up = known([](double u) { VectorXd m(2); m << 10 * u * u, 0.5 * u; return m; }, MatrixXd::Zero(2, 2));
  const Detectability d = smallest_detectable(up, VectorXd::Zero(2), sd, 2.0, {"peak", "residual"});
  EXPECT_EQ(d.weakest, 0.0);
  EXPECT_FALSE(d.below);
  ASSERT_TRUE(d.above);
  EXPECT_NEAR(*d.above, std::sqrt(0.2), 0.003);
  EXPECT_EQ(d.observable_above, "peak");
  // Strong at the low end of the prior (a soft spring): detectable below 1 - sqrt(2 / c).
  const auto down = known([](double u) { VectorXd m(2); m << 10 * (1 - u) * (1 - u), 0; return m; }, MatrixXd::Zero(2, 2));
  const Detectability e = smallest_detectable(down, VectorXd::Zero(2), sd);
  EXPECT_EQ(e.weakest, 1.0);
  ASSERT_TRUE(e.below);
  EXPECT_FALSE(e.above);
  EXPECT_NEAR(*e.below, 1 - std::sqrt(0.2), 0.003);
  // The baseline inside the prior (20 (u - 0.5)^2): detectable on both sides, sqrt(0.1) away.
  const auto mid = known([](double u) { VectorXd m(2); m << 20 * (u - 0.5) * (u - 0.5), 0; return m; }, MatrixXd::Zero(2, 2));
  const Detectability f = smallest_detectable(mid, VectorXd::Zero(2), sd);
  EXPECT_NEAR(f.weakest, 0.5, 0.003);
  ASSERT_TRUE(f.below && f.above);
  EXPECT_NEAR(*f.below, 0.5 - std::sqrt(0.1), 0.003);
  EXPECT_NEAR(*f.above, 0.5 + std::sqrt(0.1), 0.003);
  // Never 2 sd inside the prior.
  const auto weak = known([](double u) { VectorXd m(2); m << 1.5 * u, 0; return m; }, MatrixXd::Zero(2, 2));
  const Detectability g = smallest_detectable(weak, VectorXd::Zero(2), sd);
  EXPECT_FALSE(g.below || g.above);
}

// Curves of a known low-rank structure: x = m + 3 a phi_1 + 2 b phi_2 + 0.05 e (a, b, e
// standard normal; phi_1, phi_2 orthonormal), 60 values. The first two components must be phi_1
// and phi_2 with variances 9 and 4 (+ the 0.0025 noise), and the scores whitened.
TEST(StochasticCurveBasis, RecoversTheComponentsOfALowRankEnsembleAndWhitensTheScores) {
  std::mt19937_64 g(31);
  std::normal_distribution<double> z(0.0, 1.0);
  const int p = 60, n = 400;
  VectorXd m(p), phi1(p), phi2(p);
  for (int j = 0; j < p; ++j) {
    const double x = (j + 0.5) / p;
    m(j) = 20 * x;
    phi1(j) = std::sin(M_PI * x);
    phi2(j) = std::sin(2 * M_PI * x);
  }
  phi1.normalize();
  phi2.normalize();
  auto sample = [&](double shift1) {
    const double a = 3 * z(g) + shift1, b = 2 * z(g);
    VectorXd x = m + a * phi1 + b * phi2;
    for (int j = 0; j < p; ++j) x(j) += 0.05 * z(g);
    return x;
  };
  MatrixXd X(n, p);
  for (int k = 0; k < n; ++k) X.row(k) = sample(0).transpose();
  // Unit floor: no column is standardised (the structure is in the raw units).
  const CurveBasis b = fit_curve_basis(X, 3, VectorXd::Constant(p, 1e3));
  ASSERT_EQ(b.components.cols(), 3);
  // Directions within 8 degrees (|cos| > 0.99): the sampling error mixes the two components by
  // about sqrt(l1 l2 / n) / (l1 - l2) = 0.06 rad (Anderson 1963); measured 0.998.
  EXPECT_GT(std::abs(b.components.col(0).dot(phi1)), 0.99);
  EXPECT_GT(std::abs(b.components.col(1).dot(phi2)), 0.99);
  // Variances in floor units (1e3)^2: 9e-6 and 4e-6 within 15 % (2 standard errors of a
  // variance of 400 draws: 2 sqrt(2 / 400) = 14 %).
  EXPECT_NEAR(b.variances(0), 9e-6, 0.15 * 9e-6);
  EXPECT_NEAR(b.variances(1), 4e-6, 0.15 * 4e-6);
  EXPECT_GT(b.explained, 0.95);
  // Fresh seeds: whitened scores have mean 0 and sd 1 (within 0.15 and 12 % on 400 draws).
  MatrixXd S(n, 3);
  for (int k = 0; k < n; ++k) S.row(k) = curve_scores(b, sample(0)).transpose();
  for (int c = 0; c < 2; ++c) {
    const double mean = S.col(c).mean();
    const double sd = std::sqrt((S.col(c).array() - mean).square().sum() / (n - 1));
    EXPECT_NEAR(mean, 0.0, 0.15) << c;
    EXPECT_NEAR(sd, 1.0, 0.12) << c;
  }
  // An effect that moves the curve by 1.5 along phi_1 moves score 1 by 1.5 / 3 = 0.5 and
  // score 2 by 0 (mean of 400: within 0.15).
  double s1 = 0, s2 = 0;
  for (int k = 0; k < n; ++k) {
    const VectorXd sc = curve_scores(b, sample(1.5));
    s1 += sc(0) / n, s2 += sc(1) / n;
  }
  EXPECT_NEAR(std::abs(s1), 0.5, 0.15);
  EXPECT_NEAR(s2, 0.0, 0.15);
  // More components than the ensemble allows are refused.
  EXPECT_THROW(fit_curve_basis(X.topRows(3), 3, VectorXd()), InputError);
}

TEST(StochasticShrink, HandComputedGapsAndJackknife) {
  // Two observables, sd 1 and 2, lab y = (2, 4); baseline mean 0; emulator at the mode (1, 2).
  VectorXd y(2), sd(2), mu0 = VectorXd::Zero(2);
  y << 2, 4;
  sd << 1, 2;
  // Overall gap: sqrt((2^2 + 2^2) / 2) = 2 before, sqrt((1 + 1) / 2) = 1 predicted.
  EXPECT_NEAR(overall_gap(y, mu0, sd), 2.0, 1e-12);
  const EmulatorPrediction pred{(VectorXd(2) << 1, 2).finished(), 0.04 * MatrixXd::Identity(2, 2)};
  // Three paired seeds whose shifts are (1, 2) + (-0.3, 0), (0, 0), (+0.3, 0).
  MatrixXd base = MatrixXd::Zero(3, 2), eff(3, 2);
  eff << 0.7, 2, 1, 2, 1.3, 2;
  base.row(1) << 5, 5;  // common random numbers: a seed's own offset cancels in the pair
  eff.row(1) << 6, 7;
  const MatrixXd c0 = 0.01 * MatrixXd::Identity(2, 2);
  const ShrinkEstimate r = shrink_estimate(y, sd, mu0, c0, pred, base, eff);
  EXPECT_NEAR(r.before, 2.0, 1e-12);
  EXPECT_NEAR(r.predicted_after, 1.0, 1e-12);
  EXPECT_NEAR(r.predicted, 1.0, 1e-12);
  // Delta method: g = -(y - m) / (sd^2 p G): g0 = (-0.5, -0.25), g1 = (-0.5, -0.25);
  // Var = 0.01 (0.25 + 0.0625) + 0.04 (0.25 + 0.0625) = 0.015625, se 0.125.
  EXPECT_NEAR(r.predicted_se, 0.125, 1e-12);
  // Mean paired shift (1, 2): plain shrink 1; bias-corrected 3 * 1 - 2 * mean(theta_j) below.
  // Jackknife: leaving out seed j gives shift x = 1.15, 1, 0.85 on observable 1; the gap after
  // is sqrt(((2 - x)^2 + 1) / 2) -> theta_j = 2 - that; se = sqrt(2/3 sum (theta - mean)^2).
  double th[3], tm = 0, ss = 0;
  const double xs[3] = {1.15, 1.0, 0.85};
  for (int j = 0; j < 3; ++j) tm += (th[j] = 2 - std::sqrt(((2 - xs[j]) * (2 - xs[j]) + 1) / 2)) / 3;
  for (double t : th) ss += (t - tm) * (t - tm);
  EXPECT_NEAR(r.realised_se, std::sqrt(2.0 / 3.0 * ss), 1e-12);
  EXPECT_NEAR(r.realised, 3 * 1.0 - 2 * tm, 1e-12);
  EXPECT_NEAR(r.realised_after, 2.0 - r.realised, 1e-12);
  EXPECT_THROW(shrink_estimate(y, sd, mu0, c0, pred, base.topRows(1), eff.topRows(1)), InputError);
}

TEST(StochasticShrink, JackknifeErrorMatchesTheScatterOfTheRealisedShrink) {
  // Linear model: an effect shifts 4 observables by d = (3, 1, -2, 0.5) sd; paired seeds share
  // a specimen offset (sd 1) and add their own noise (sd 0.5) with the effect. Over 2000 trials
  // of S = 8 seeds: the bias-corrected realised shrink is within 0.02 of the true one (the
  // uncorrected one was 0.029 low), and the jackknife standard error matches the trials' sd
  // within 15 %.
  std::mt19937_64 g(32);
  std::normal_distribution<double> z(0.0, 1.0);
  const int p = 4, S = 8, trials = 2000;
  VectorXd d(p), sd = VectorXd::Ones(p), mu0 = VectorXd::Zero(p);
  d << 3, 1, -2, 0.5;
  const VectorXd y = 0.8 * d;  // the lab sits at 80 % of the effect
  const EmulatorPrediction pred{d, MatrixXd::Zero(p, p)};
  const double truth = overall_gap(y, mu0, sd) - overall_gap(y, d, sd);
  std::vector<double> shrink, se;
  for (int t = 0; t < trials; ++t) {
    MatrixXd base(S, p), eff(S, p);
    for (int k = 0; k < S; ++k)
      for (int i = 0; i < p; ++i) {
        const double specimen = z(g);
        base(k, i) = specimen;
        eff(k, i) = specimen + d(i) + 0.5 * z(g);
      }
    const ShrinkEstimate r = shrink_estimate(y, sd, mu0, MatrixXd::Zero(p, p), pred, base, eff);
    shrink.push_back(r.realised);
    se.push_back(r.realised_se);
  }
  double m = 0, v = 0, mse = 0;
  for (int t = 0; t < trials; ++t) m += shrink[t] / trials, mse += se[t] / trials;
  for (double x : shrink) v += (x - m) * (x - m) / (trials - 1);
  EXPECT_NEAR(m, truth, 0.02);
  EXPECT_NEAR(mse, std::sqrt(v), 0.15 * std::sqrt(v));
}

}  // namespace
