// Sim-to-real gap diagnosis (analysis/diagnosis*.h): features against analytic curves, input
// errors, calibration of a known signature, and the blind harness on an analytic model whose
// hidden effects are known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>

#include "analysis/diagnosis.h"
#include "analysis/diagnosis_run.h"
#include "tests/support/expect_error.h"

namespace {
using namespace analysis;
namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("gb_diagnosis_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

std::string write(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string p = dir + "/" + name;
  std::ofstream(p) << text;
  return p;
}

// Piecewise-linear stress: slope k up to the peak P at x_p, then straight down to R at x_end.
// Vertical: straight down by c to x_c, then up at rate r.
struct Shape {
  double k = 100, P = 30, xp = 0.6, R = 24, c = 0.05, xc = 0.2, r = 0.2, x_end = 2.0;
};
ShearCurve shape_curve(const Shape& s, std::size_t n = 401) {
  ShearCurve c;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = s.x_end * static_cast<double>(i) / (n - 1);
    const double xk = s.P / s.k;  // stress reaches P at P / k, flat until x_p
    double tau = x < xk ? s.k * x : (x < s.xp ? s.P : s.P + (s.R - s.P) * (x - s.xp) / (s.x_end - s.xp));
    const double v = x < s.xc ? -s.c * x / s.xc : -s.c + s.r * (x - s.xc);
    c.displacement_mm.push_back(x);
    c.shear_stress_kPa.push_back(tau);
    c.vertical_mm.push_back(v);
  }
  return c;
}

double feature(const std::vector<double>& v, const std::string& name) {
  const auto& n = curve_feature_names();
  return v[static_cast<std::size_t>(std::find(n.begin(), n.end(), name) - n.begin())];
}

TEST(DiagnosisFeatures, PiecewiseLinearCurveGivesItsOwnParameters) {
  Shape s;
  FeatureSettings fs;
  fs.stiffness_window_mm = 0.2;
  fs.residual_window_mm = 0.2;
  fs.dilation_window_mm = 0.5;
  fs.smoothing_mm = 0.0;  // exact features of the samples
  const auto f = curve_feature_values(shape_curve(s), fs);
  EXPECT_NEAR(feature(f, "initial_stiffness"), s.k, 1e-9 * s.k);
  EXPECT_NEAR(feature(f, "peak"), s.P, 1e-9);
  EXPECT_NEAR(feature(f, "displacement_at_peak"), s.P / s.k, 5e-3 + 1e-9);  // first sample at the plateau
  EXPECT_NEAR(feature(f, "softening_drop"), s.P - s.R, 1e-9);
  EXPECT_NEAR(feature(f, "residual"), s.R + 0.5 * (s.P - s.R) * 0.2 / 1.4, 0.02);  // mean of a straight line
  EXPECT_NEAR(feature(f, "max_contraction"), s.c, 1e-9);
  EXPECT_NEAR(feature(f, "displacement_at_max_contraction"), s.xc, 1e-9);
  EXPECT_NEAR(feature(f, "max_dilation_rate"), s.r, 1e-9);
  EXPECT_NEAR(feature(f, "total_dilation"), s.r * (s.x_end - s.xc), 1e-9);
  // Softening slope: the whole post-peak curve is not one straight line (plateau then drop);
  // over the drop alone it is (R - P) / (x_end - x_p).
  Shape sharp = s;
  sharp.xp = s.P / s.k;
  const auto g = curve_feature_values(shape_curve(sharp), fs);
  EXPECT_NEAR(feature(g, "softening_slope"), (s.R - s.P) / (s.x_end - sharp.xp), 1e-6);
}

TEST(DiagnosisFeatures, CurveShorterThanTheWindowsIsRefused) {
  Shape s;
  s.x_end = 0.1;
  EXPECT_THROW(curve_feature_values(shape_curve(s), FeatureSettings{}), InputError);
}

TEST(DiagnosisLab, BadCurvesGetMessagesNamingFileAndProblem) {
  const std::string d = temp_dir("bad");
  const std::string good = "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,normal_stress_kPa\n"
                           "0,0,0,50\n0.1,5,-0.01,50\n0.2,9,-0.02,50\n";
  auto expect_error = [&](const std::vector<std::string>& files, const std::vector<double>& s, const std::string& what) {
    try {
      read_lab_groups(files, s);
      FAIL() << "no error for " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error({write(d, "missing.csv", "shear_displacement_mm,vertical_displacement_mm\n0,0\n1,1\n")}, {50},
               "missing.csv: missing column 'shear_stress_kPa'");
  expect_error({write(d, "text.csv", "shear_displacement_mm,shear_stress_kPa\n0,0\n0.1,abc\n")}, {50}, "text.csv");
  expect_error({write(d, "back.csv", "shear_displacement_mm,shear_stress_kPa\n0,0\n0.2,1\n0.1,2\n")}, {50}, "back.csv");
  expect_error({write(d, "flat.csv", "shear_displacement_mm,shear_stress_kPa\n0,0\n0.2,1\n0.2,2\n")}, {50},
               "does not increase");
  const std::string a = write(d, "a.csv", good);
  std::string other = good;
  for (std::size_t p; (p = other.find(",50\n")) != std::string::npos;) other.replace(p, 4, ",100\n");
  const std::string b = write(d, "b.csv", other);
  expect_error({a, b}, {50}, "b.csv: normal_stress_kPa averages 100 kPa, but 50 kPa is declared");
  const auto groups = read_lab_groups({a, b}, {50, 100});
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[1].normal_stress_kPa, 100);
}

TEST(DiagnosisEffects, LibraryErrorsNameFileLineAndRule) {
  const std::string d = temp_dir("lib");
  auto expect_error = [&](const std::string& text, const std::string& what) {
    const std::string f = write(d, "e.lib", text);
    gb_test::expect_input_error([&] { read_effect_library(f); }, {what});
  };
  expect_error("effect a\n parameter = X/y\n prior = -0.1, 0.5\n bounds = 0, 10\nend\n",
               "line 1: effect a: prior -0.1, 0.5 lies outside the physical bounds 0, 10 of X/y");
  expect_error("effect a\n parameter = X/y\n prior = 0, 5\n scale = log\nend\n", "log-scale prior needs a positive low end");
  expect_error("effect a\n parameter = X/y\n prior = 1, 5\n colour = red\nend\n", "line 4: unknown key 'colour'");
  expect_error("effect a\n prior = 1, 5\nend\n", "effect a: no 'parameter'");
  const std::string ok = write(d, "ok.lib", "effect a\n parameter = X/y\n prior = 1, 5\n set X/on = true\nend\n");
  const auto lib = read_effect_library(ok);
  ASSERT_EQ(lib.size(), 1u);
  EXPECT_EQ(lib[0].settings.size(), 1u);
  try {
    select_effects(lib, {"cap_tlit"}, "run.prm: Diagnosis/effects");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown effect 'cap_tlit'. known: a"), std::string::npos) << e.what();
  }
  // The shipped library reads.
  EXPECT_GE(read_effect_library(std::string(GB_SOURCE_DIR) + "/scenarios/diagnose/effects.lib").size(), 8u);
}

// A prior on the void ratio reached (issue 13, item 5): the unit scale becomes Delta e, mapped
// onto the control through the design's mean shifts, linear between them.
TEST(DiagnosisEffects, AVoidRatioPriorMapsDeltaEOntoTheControl) {
  const std::string d = temp_dir("vr_lib");
  auto expect_error = [&](const std::string& text, const std::string& what) {
    const std::string f = write(d, "e.lib", text);
    gb_test::expect_input_error([&] { read_effect_library(f); }, {what});
  };
  expect_error("effect a\n parameter = X/y\n prior = 0, 1\n prior void ratio = -0.03, 0.03\nend\n",
               "line 1: effect a: 'prior void ratio' needs 'stage = preparation'");
  expect_error("effect a\n parameter = X/y\n prior = 0, 1\n stage = preparation\n prior void ratio = 0.03, -0.03\nend\n",
               "line 1: effect a: prior void ratio 0.03, -0.03 must be finite with low < high");
  auto lib = read_effect_library(std::string(GB_SOURCE_DIR) + "/tests/inputs/diagnose/void_ratio_prior.lib");
  ASSERT_EQ(lib.size(), 1u);
  Effect e = lib[0];
  ASSERT_TRUE(e.void_ratio_prior);
  EXPECT_FALSE(e.on_void_ratio_scale());
  EXPECT_DOUBLE_EQ(e.from_unit(0.5), 0.25);  // the control's scale until the map is set
  // The shifts the blind-size design reached (docs/diagnosis.md, "Detectability at the quick size").
  const std::vector<double> u{0, 0.25, 0.5, 0.75, 1}, shift{-0.060, 0.014, 0.043, 0.062, 0.083};
  set_void_ratio_map(e, u, shift);
  ASSERT_TRUE(e.on_void_ratio_scale());
  // u = 0 is Delta e = -0.03: (-0.03 + 0.060) / 0.074 of the first design interval (friction 0 - 0.125).
  EXPECT_NEAR(e.from_unit(0.0), 0.125 * 0.030 / 0.074, 1e-12);
  // u = 1 is Delta e = +0.03: 16 / 29 of the second interval (0.125 - 0.25).
  EXPECT_NEAR(e.from_unit(1.0), 0.125 + 0.125 * 0.016 / 0.029, 1e-12);
  EXPECT_NEAR(e.void_ratio_shift(0.5), 0.0, 1e-15);
  for (double x : {0.0, 0.2, 0.5, 0.9, 1.0}) EXPECT_NEAR(e.to_unit(e.from_unit(x)), x, 1e-12) << x;
  // A design magnitude sits at the shift it reached.
  EXPECT_NEAR(e.void_ratio_shift(e.to_unit(0.25)), 0.043, 1e-12);
  EXPECT_NE(e.format(e.from_unit(0.5)).find("(Delta e "), std::string::npos) << e.format(e.from_unit(0.5));
  EXPECT_NE(e.prior_text().find("Delta e -0.03 to +0.03"), std::string::npos) << e.prior_text();
  // A control that lowers e maps the same way (the knots decrease).
  Effect f = lib[0];
  set_void_ratio_map(f, u, {0.05, 0.02, 0.0, -0.02, -0.05});
  EXPECT_NEAR(f.void_ratio_shift(f.to_unit(f.from_unit(0.3))), -0.03 + 0.3 * 0.06, 1e-12);
  EXPECT_NEAR(f.from_unit(0.5), 0.25, 1e-12);  // Delta e 0 at the middle design magnitude
  auto map_error = [&](const std::vector<double>& s, const std::string& what) {
    Effect g = lib[0];
    gb_test::expect_input_error([&] { set_void_ratio_map(g, u, s); }, {what});
  };
  map_error({-0.06, 0.014, 0.010, 0.062, 0.083}, "the void ratio reached is not strictly monotone in Preparation/preparation friction");
  map_error({-0.02, 0.0, 0.01, 0.02, 0.025}, "prior void ratio -0.03, +0.03 lies outside the shifts its design reached, -0.02 to +0.025");
}

TEST(DiagnosisCalibration, RecoversTheMagnitudeOfALinearSignature) {
  Effect e;
  e.name = "lin";
  e.prior_low = 1.0;
  e.prior_high = 100.0;
  e.log_scale = true;
  EffectScan scan;
  scan.effect = &e;
  for (double u : {0.0, 1.0 / 3, 2.0 / 3, 1.0}) {
    scan.magnitudes.push_back(e.from_unit(u));
    scan.features.push_back({{"peak @ 50 kPa", 20 + 10 * u}, {"residual @ 50 kPa", 18.0}});
  }
  Target peak{50, "peak", 25.0, 1.0, 3, "replicates"}, res{50, "residual", 18.0, 1.0, 3, "replicates"};
  const std::vector<Target> t{peak, res};
  const GapReport before = gaps(t, {{"peak @ 50 kPa", 20.0}, {"residual @ 50 kPa", 18.0}});
  const auto c = calibrate(scan, t, before);
  ASSERT_TRUE(c);
  EXPECT_NEAR(e.to_unit(c->magnitude), 0.5, 0.003);  // 10 at u = 0.5 of 1..100 on log scale
  // chi2 = (10 du)^2 / (1 + 1/3) <= 1: |du| <= 0.115
  EXPECT_NEAR(e.to_unit(c->high) - e.to_unit(c->magnitude), std::sqrt(4.0 / 3.0) / 10, 0.005);
  EXPECT_NEAR(c->after.overall, 0.0, 0.02);
  EXPECT_FALSE(c->flat);
}

TEST(DiagnosisCache, KeyIgnoresWhereCacheAndBaselineLie) {
  const std::string a = temp_dir("cache_a"), b = temp_dir("cache_b");
  const std::string base_a = write(a, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  const std::string base_b = write(b, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  std::ostringstream log;
  ProcessRunner ra("/bin/true", base_a, a + "/cache", 1, log), rb("/bin/true", base_b, b + "/cache", 1, log);
  RunSpec r;
  r.settings = {{"Cap/tilt stiffness", "0.5"}};
  const std::string ka = ra.cache_key(ra.parameter_text(r, a + "/cache/0123/specimen.ckpt"));
  EXPECT_EQ(ka, rb.cache_key(rb.parameter_text(r, b + "/cache/0123/specimen.ckpt")));
  r.settings = {{"Cap/tilt stiffness", "0.6"}};
  EXPECT_NE(ka, ra.cache_key(ra.parameter_text(r, a + "/cache/0123/specimen.ckpt")));
  const std::string base_c = write(b, "other.prm", "subsection Box\n  set diameter = 0.03\nend\n");
  ProcessRunner rc("/bin/true", base_c, b + "/cache", 1, log);
  r.settings = {{"Cap/tilt stiffness", "0.5"}};
  EXPECT_NE(ka, rc.cache_key(rc.parameter_text(r, b + "/cache/0123/specimen.ckpt")))
      << "a changed baseline is a new run";
}

// An analytic "simulation": each effect moves one or two shape parameters by a known amount,
// and each seed shifts the specimen a little (a realisation).
class AnalyticRunner : public SimulationRunner {
 public:
  double peak_shift = 0.0;  // kPa on the peak and the residual (a "reference model": 2 in one test)
  double plate_scale = 1.0;  // strength of the plate friction's effect (a reference model's: 0.5)
  std::vector<std::optional<SimCurve>> run(const std::vector<RunSpec>& runs) override {
    std::vector<std::optional<SimCurve>> out;
    for (const RunSpec& r : runs) {
      Shape s;
      std::mt19937_64 g(r.seed);
      std::normal_distribution<double> n(0.0, 1.0);
      s.P += 0.3 * n(g), s.k += 3 * n(g), s.c += 0.002 * n(g), s.r += 0.005 * n(g), s.R += 0.3 * n(g);
      s.P += peak_shift, s.R += peak_shift;
      // Cap tilt growing linearly with the displacement to theta at the end (rad).
      double theta = 0.002 + 0.0003 * n(g);
      for (const auto& [p, v] : r.settings) {
        const double m = std::stod(v);
        if (p == "Cap/tilt stiffness") s.r -= 0.1 * (1 - std::log10(m));  // 0.1 .. 10 -> r 0.2 .. 0.0
        if (p == "Material plate/friction") s.P += 10 * m * plate_scale, s.R += 10 * m * plate_scale;
        if (p == "Box/lateral") s.k /= (1 + 3 * m);
        if (p == "Preparation/friction") s.c += 0.1 * m, s.P -= 4 * m;
        if (p == "Cap/eccentricity") theta += 0.002 * m;  // moves the tilt only
      }
      ShearCurve c = shape_curve(s, 201);
      std::vector<double> tilt;
      for (double x : c.displacement_mm) tilt.push_back(theta * x / s.x_end);
      out.push_back(sim_curve(std::move(c), std::move(tilt)));
      // The specimen's void ratio: 0.7, seed sd 0.005 (a stream of its own), + 0.05 per unit of
      // preparation friction.
      std::mt19937_64 ge(r.seed + 7919);
      std::normal_distribution<double> ne(0.0, 1.0);
      out.back()->void_ratio = 0.7 + 0.005 * ne(ge);
      for (const auto& [p, v] : r.settings)
        if (p == "Preparation/friction") out.back()->void_ratio += 0.05 * std::stod(v);
    }
    return out;
  }
};

Effect make_effect(const std::string& name, const std::string& param, double lo, double hi, bool log) {
  const Effect d;  // no physical bounds, no baseline value, no fixed settings
  return {name, "", param, "", lo, hi, d.bound_low, d.bound_high, log, false, {}, {}, {}, {}, {}};
}

// The feature windows and the measurement noise of the tests on the analytic model.
FeatureSettings analytic_features() { return {0.1, 0.2, 0.3, 0.02}; }  // windows and smoothing (mm)
MeasurementNoise analytic_noise() {
  MeasurementNoise noise;
  noise.stress_kPa = 0.1;
  noise.vertical_mm = 0.001;
  return noise;
}

TEST(DiagnosisBlind, AnalyticModelEffectsAreIdentified) {
  DiagnosisSetup base;
  base.effects = {make_effect("tilt", "Cap/tilt stiffness", 0.1, 1.0, true),
                  make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                  make_effect("lateral", "Box/lateral", 0.1, 1.0, false),
                  make_effect("looser", "Preparation/friction", 0.2, 1.0, false)};
  base.grid_points = 5;
  base.features = analytic_features();
  BlindSettings b;
  b.cases = 10;  // each effect twice, "none" twice
  b.replicates = 4;
  b.noise = analytic_noise();
  AnalyticRunner runner;
  auto cases = draw_blind_cases(base.effects, b);
  ASSERT_EQ(cases.size(), 10u);
  std::ostringstream log;
  const BlindScores s = run_blind(cases, base, b, runner, temp_dir("blind"), log);
  EXPECT_EQ(s.effect_cases, 8u);
  EXPECT_EQ(s.none_cases, 2u);
  EXPECT_GE(s.top1(), 0.8) << blind_table_markdown(cases, s);
  EXPECT_LE(s.false_rate(), 0.5) << blind_table_markdown(cases, s);
  EXPECT_LT(s.median_magnitude_error, 0.15) << blind_table_markdown(cases, s);
}

// The ensemble method end to end on the analytic model: a noise model from 20 baseline seeds,
// held-out seeds for the threshold, emulators from 5 magnitudes x 6 seeds, and a fixed case
// list scored on detectability.
TEST(DiagnosisEnsemble, AnalyticModelCaseListIsScoredOnDetectability) {
  const std::vector<Effect> effects = {make_effect("tilt", "Cap/tilt stiffness", 0.1, 1.0, true),
                                       make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                                       make_effect("lateral", "Box/lateral", 0.1, 1.0, false),
                                       make_effect("looser", "Preparation/friction", 0.2, 1.0, false)};
  const FeatureSettings fs = analytic_features();
  MeasurementNoise noise = analytic_noise();
  EnsembleSettings es;
  es.components = 0;  // the ten features alone (whole-curve components: the next test)
  AnalyticRunner runner;
  std::ostringstream log;
  const EnsembleLibrary lib = build_ensemble_library(all_feature_keys({50}), {50}, effects, fs, noise, es, runner, log);
  EXPECT_EQ(lib.simulations, 30u + 4u * 5u * 6u);
  EXPECT_EQ(lib.noise.ensemble, 20u);
  // Detectability of plate friction: the peak moves 10 m kPa against a seed sd of 0.3 kPa,
  // so 2 sd are reached at 0.06 above the baseline's own friction 0 (prior 0.05 - 0.5: at once).
  EXPECT_EQ(lib.detectability[1].weakest, 0.0);
  ASSERT_TRUE(lib.detectability[1].above);
  EXPECT_LT(*lib.detectability[1].above, 0.1);
  const std::string d = temp_dir("ensemble");
  const std::string list = write(d, "cases.csv",
                                 "# effect, magnitude, replicate seeds, stresses, noise kPa, noise mm\n"
                                 "tilt, 0.15, 301 302 303, 50, 0.1, 0.001\n"
                                 "plate_friction, 0.4, 311 312 313, 50, 0.1, 0.001\n"
                                 "lateral, 0.8, 321 322 323, 50, 0.1, 0.001\n"
                                 "looser, 0.9, 331 332 333, 50, 0.1, 0.001\n"
                                 "none, -, 341 342 343, 50, 0.1, 0.001\n"
                                 "none, -, 351 352 353, 50, 0.1, 0.001\n"
                                 "tilt+plate_friction, 0.2+0.3, 361 362 363, 50, 0.1, 0.001\n");
  std::vector<EnsembleBlindCase> cases;
  for (const auto& c : read_blind_case_list(list, effects, {50})) {
    cases.emplace_back();
    cases.back().truth = c;
  }
  ASSERT_EQ(cases.size(), 7u);
  const EnsembleBlindScores s = run_blind_ensemble(cases, lib, effects, fs, es, runner, d + "/out", log);
  const std::string table = ensemble_blind_markdown(cases, s) + "\n" + log.str();
  EXPECT_EQ(s.detectable, 4u) << table;
  EXPECT_EQ(s.detectable_right, 4u) << table;
  EXPECT_EQ(s.none, 2u);
  EXPECT_EQ(s.false_attributions, 0u) << table;
  // The pair moves the dilation (tilt) and the peak and residual (plate friction): no single
  // effect's emulator reaches both, every single effect is ruled out, and the additive pair of
  // the two is the answer (the realised shrink of both together: within 15 % of the predicted).
  EXPECT_EQ(cases[6].answer, Answer::pair) << table;
  EXPECT_EQ(cases[6].set, (std::vector<std::string>{"tilt", "plate_friction"})) << table;
  EXPECT_EQ(s.pairs_right, 1u) << table;
  ASSERT_TRUE(cases[6].shrink) << table;
  EXPECT_NEAR(cases[6].shrink->realised, cases[6].shrink->predicted, 0.15 * cases[6].shrink->predicted) << table;
  // The 90 % intervals: 2 of the 4 hold the truth; the others miss it by at most 0.02 of the
  // prior range (the quadratic emulators' lack of fit near the kink where the dilation rate of
  // the analytic model reaches 0). Required: every miss within 0.05.
  EXPECT_GE(s.covered, 2u) << table;
  for (const auto& c : cases) {
    if (c.truth.effects.size() != 1) continue;
    EXPECT_LT(std::max({0.0, c.u_low - c.u_true, c.u_true - c.u_high}), 0.05) << table;
  }
  EXPECT_TRUE(fs::exists(d + "/out/blind_cases.csv"));
}

// The realised pair test (issue 13, item 3) on the analytic model with an effect whose
// quadratic emulator misses between its design magnitudes: the lateral compliance over two
// decades ("wide": k / (1 + 3 m), m from 0.03 to 30 on a log scale). Where the emulator misses,
// a partner's free magnitude takes up the miss and the pair beats the effect alone in emulated
// evidence; runs of the effect alone and of the pair at their modes decide instead.
TEST(DiagnosisEnsemble, TheRealisedPairTestKeepsALackOfFitPairOutAndAWeakPartnerIn) {
  const std::vector<Effect> effects = {make_effect("tilt", "Cap/tilt stiffness", 0.1, 1.0, true),
                                       make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                                       make_effect("looser", "Preparation/friction", 0.2, 1.0, false),
                                       make_effect("wide", "Box/lateral", 0.03, 30.0, true)};
  const FeatureSettings fs = analytic_features();
  const MeasurementNoise noise = analytic_noise();
  EnsembleSettings es;
  es.components = 0;
  AnalyticRunner runner;
  std::ostringstream log;
  const EnsembleLibrary lib = build_ensemble_library(all_feature_keys({50}), {50}, effects, fs, noise, es, runner, log);
  const std::string d = temp_dir("pair_test");
  std::string text = "# effect, magnitude, replicate seeds, stresses, noise kPa, noise mm\n";
  int seed = 1001;
  auto add = [&](const std::string& c) {
    text += c + ", " + std::to_string(seed) + " " + std::to_string(seed + 1) + " " + std::to_string(seed + 2) + ", 50, 0.1, 0.001\n";
    seed += 3;
  };
  const std::vector<std::string> singles = {"wide, 3", "wide, 10", "tilt, 0.3", "looser, 0.5", "plate_friction, 0.3"};
  const std::vector<std::string> pairs = {"tilt+plate_friction, 0.3+0.05", "looser+plate_friction, 0.5+0.05", "tilt+wide, 0.3+0.06", "plate_friction+wide, 0.3+0.05"};
  for (int rep = 0; rep < 3; ++rep) {
    for (const auto& c : singles) add(c);
    for (const auto& c : pairs) add(c);
  }
  const std::string list = write(d, "cases.csv", text);
  auto run = [&](bool realised) {
    EnsembleSettings e = es;
    if (realised) e.pair_test_realised = true;
    else e.pair_threshold = 0.0;  // the emulated evidence alone decides
    std::vector<EnsembleBlindCase> cases;
    for (const auto& c : read_blind_case_list(list, effects, {50})) {
      cases.emplace_back();
      cases.back().truth = c;
    }
    run_blind_ensemble(cases, lib, effects, fs, e, runner, d + (realised ? "/realised" : "/emulated"), log);
    return cases;
  };
  auto count = [](const std::vector<EnsembleBlindCase>& cases, std::size_t members, bool want_pair) {
    std::size_t k = 0;
    for (const auto& c : cases)
      if (c.truth.effects.size() == members) k += want_pair ? c.answer == Answer::pair && c.set.size() == 2 &&
                                                                 std::is_permutation(c.set.begin(), c.set.end(), c.truth.effects.begin())
                                                            : c.answer != Answer::pair;
    return k;
  };
  const auto emulated = run(false), realised = run(true);
  std::string table;
  for (std::size_t i = 0; i < realised.size(); ++i)
    table += std::to_string(i + 1) + ": " + emulated[i].text + "\n   " + realised[i].text + "\n";
  // By the emulated evidence alone the lack of fit makes pairs of single effects: "wide" at 3
  // (between its design magnitudes 1.9 and 7.5) with plate friction at the top of its prior.
  std::size_t lack_of_fit_pairs = 0, tested = 0, tested_pairs = 0;
  for (std::size_t i = 0; i < emulated.size(); ++i)
    if (emulated[i].truth.effects == std::vector<std::string>{"wide"} && emulated[i].truth.magnitudes[0] == 3.0)
      lack_of_fit_pairs += emulated[i].answer == Answer::pair;
  EXPECT_GE(lack_of_fit_pairs, 2u) << table;
  EXPECT_LT(count(emulated, 1, false), 15u) << table;
  // The runs at the modes keep every single effect single (the pair's runs miss the data by
  // thousands in log likelihood there) ...
  EXPECT_EQ(count(realised, 1, false), 15u) << table;
  for (const auto& c : realised) {
    if (c.truth.effects == std::vector<std::string>{"wide"} && c.truth.magnitudes[0] == 3.0) {
      EXPECT_EQ(c.set, std::vector<std::string>{"wide"}) << table;
    }
  }
  // ... and answer the true pairs as often as the emulated evidence does, among them a weak
  // partner beside a surviving best effect (tilt 0.3 with plate friction 0.05, 0.5 kPa on the
  // peak), which the runs confirm.
  EXPECT_EQ(count(realised, 2, true), count(emulated, 2, true)) << table;
  EXPECT_GE(count(realised, 2, true), 6u) << table;
  for (const auto& c : realised)
    if (c.text.find("Tested by runs") != std::string::npos) ++tested, tested_pairs += c.answer == Answer::pair;
  EXPECT_GE(tested, 4u) << table;
  EXPECT_GE(tested_pairs, 1u) << table;
  // Bad settings: the test needs realised runs.
  EnsembleSettings bad = es;
  bad.pair_test_realised = true;
  bad.realise_seeds = 0;
  gb_test::expect_input_error([&] { check_ensemble_settings(bad, "run.prm: Ensemble"); },
                              {"run.prm: Ensemble/pair threshold = realised: needs realise seeds >= 2"});
}

TEST(DiagnosisEnsemble, BadCaseListsAndSettingsNameFileLineAndCount) {
  const std::vector<Effect> effects = {make_effect("tilt", "Cap/tilt stiffness", 0.1, 1.0, true)};
  const std::string d = temp_dir("case_list");
  auto expect_error = [&](const std::string& text, const std::string& what) {
    const std::string f = write(d, "c.csv", text);
    gb_test::expect_input_error([&] { read_blind_case_list(f, effects, {50, 100}); }, {what});
  };
  expect_error("# list\ntilt, 0.5, 1 2 3, 50, 0.1, 0.001\ncap_tlit, 0.5, 1 2 3, 50, 0.1, 0.001\n",
               "c.csv: line 3: unknown effect 'cap_tlit'. known: tilt");
  expect_error("tilt, 5, 1 2 3, 50, 0.1, 0.001\n", "c.csv: line 1: magnitude 5 of tilt lies outside its prior 0.1, 1");
  expect_error("tilt, 0.5, 7, 50, 0.1, 0.001\n", "c.csv: line 1: 1 replicate seed(s); a case needs at least 2");
  expect_error("tilt, 0.5, 7 8, 75, 0.1, 0.001\n", "c.csv: line 1: stress 75 kPa: the baseline ensemble is run at 50, 100 kPa only");
  expect_error("tilt, 0.5, 7 8, 50\n", "c.csv: line 1: expected 6 fields");
  // A '+' of an exponent is part of the number, a '+' between numbers separates a pair's.
  const std::vector<Effect> two = {make_effect("stiff", "Material particle/Young's modulus", 1e8, 3e9, true),
                                   make_effect("tilt", "Cap/tilt stiffness", 0.1, 1.0, true)};
  const auto read = read_blind_case_list(write(d, "e.csv", "stiff, 1.2e+09, 1 2, 50, 0.1, 0.001\n"
                                                           "stiff+tilt, 4.5E+08+0.25, 3 4, 50, 0.1, 0.001\n"),
                                         two, {50});
  ASSERT_EQ(read.size(), 2u);
  ASSERT_EQ(read[0].magnitudes.size(), 1u);
  EXPECT_DOUBLE_EQ(read[0].magnitudes[0], 1.2e9);
  ASSERT_EQ(read[1].magnitudes.size(), 2u);
  EXPECT_DOUBLE_EQ(read[1].magnitudes[0], 4.5e8);
  EXPECT_DOUBLE_EQ(read[1].magnitudes[1], 0.25);
  gb_test::expect_input_error([&] { read_blind_case_list(write(d, "f.csv", "stiff+tilt, 4.5e8, 3 4, 50, 0.1, 0.001\n"), two, {50}); },
                              {"f.csv: line 1: 2 effect(s) but 1 magnitude(s)"});
  EnsembleSettings es;
  es.noise_seeds = 8;
  try {
    check_ensemble_settings(es, "run.prm: Ensemble");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "run.prm: Ensemble/noise seeds = 8: the noise model needs at least 20 baseline seeds per normal stress");
  }
}

// The void ratio the specimens reached (issue 13, item 5): the baseline's mean and seed sd, and
// a preparation-stage effect's shift per design magnitude, against the analytic model's 0.7,
// sd 0.005 and +0.05 per unit of preparation friction.
TEST(DiagnosisEnsemble, ReportsTheVoidRatioEachDesignReached) {
  Effect looser = make_effect("looser", "Preparation/friction", 0.2, 1.0, false);
  looser.preparation = true;
  const std::vector<Effect> effects = {make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false), looser};
  EnsembleSettings es;
  es.components = 0;
  AnalyticRunner runner;
  std::ostringstream log;
  const EnsembleLibrary lib =
      build_ensemble_library(all_feature_keys({50}), {50}, effects, analytic_features(), analytic_noise(), es, runner, log);
  ASSERT_EQ(lib.baseline_void_ratio.size(), 1u);
  // 20 noise seeds: the mean within 3 standard errors (0.0034), the sd within a factor 1.6.
  EXPECT_NEAR(lib.baseline_void_ratio[0], 0.7, 0.0034);
  EXPECT_GT(lib.baseline_void_ratio_sd[0], 0.005 / 1.6);
  EXPECT_LT(lib.baseline_void_ratio_sd[0], 0.005 * 1.6);
  ASSERT_EQ(lib.void_ratio_reached.size(), 2u);
  ASSERT_EQ(lib.void_ratio_reached[1].size(), 5u);
  for (const auto& v : lib.void_ratio_reached[1]) {
    // 6 seeds against the 20-seed baseline mean: standard error 0.005 sqrt(1/6 + 1/20) = 0.0023.
    EXPECT_NEAR(v.mean_shift, 0.05 * looser.from_unit(v.u), 3 * 0.0023) << v.u;
    EXPECT_EQ(v.runs, 6u);
  }
  // Shear-stage effects shear the baseline's specimens: no shift at all.
  for (const auto& v : lib.void_ratio_reached[0]) EXPECT_NEAR(v.mean_shift, 0.0, 3 * 0.0023);
  // Between design magnitudes linear: u = 0.375 lies midway between 0.25 and 0.5.
  const auto& r = lib.void_ratio_reached[1];
  EXPECT_DOUBLE_EQ(void_ratio_shift_at(lib, 1, 0.375), 0.5 * (r[1].mean_shift + r[2].mean_shift));
  EXPECT_DOUBLE_EQ(void_ratio_shift_at(lib, 1, 1.0), r[4].mean_shift);
  const std::string md = void_ratio_markdown(lib);
  EXPECT_NE(md.find("| looser | 1 |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| plate_friction |"), std::string::npos) << md;
}

// The analytic library of plate friction and a lateral spring at 50 kPa, features only.
EnsembleLibrary plate_and_lateral_library(EnsembleSettings& es) {
  const static std::vector<Effect> effects = {make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                                              make_effect("lateral", "Box/lateral", 0.1, 1.0, false)};
  es.components = 0;
  AnalyticRunner runner;
  std::ostringstream log;
  return build_ensemble_library(all_feature_keys({50}), {50}, effects, analytic_features(), analytic_noise(), es, runner, log);
}

// Lab targets of 3 replicates at a library's baseline mean, each feature times factor(feature)
// plus shift(feature).
std::vector<Target> lab_at_baseline(const EnsembleLibrary& lib, const std::function<double(const std::string&)>& factor,
                                    const std::function<double(const std::string&)>& shift) {
  std::vector<Target> lab;
  for (std::size_t k = 0; k < lib.keys.size(); ++k) {
    Target t;
    t.normal_stress_kPa = 50;
    t.feature = lib.keys[k].substr(0, lib.keys[k].find(" @ "));
    t.mean = lib.noise.mean(static_cast<Eigen::Index>(k)) * factor(t.feature) + shift(t.feature);
    t.n = 3;
    lab.push_back(t);
  }
  return lab;
}

// Model discrepancy (issue 13, item 11): lab data whose peaks are the model's + 10 % at no effect
// are attributed without it and need no effect once the discrepancy (offset +0.1, sd 0.01)
// is stated; bad discrepancy entries name the entry and the item.
TEST(DiagnosisEnsemble, AStatedDiscrepancyTakesAKnownModelOffsetOffTheData) {
  EnsembleSettings es;
  const EnsembleLibrary lib = plate_and_lateral_library(es);
  const auto lab = lab_at_baseline(
      lib, [](const std::string& f) { return f == "peak" ? 1.1 : 1.0; }, [](const std::string&) { return 0.0; });
  const EnsembleDiagnosis without = diagnose_ensemble(lib, lab, es);
  EXPECT_TRUE(without.decision.answer != Answer::no_effect_needed && without.decision.answer != Answer::not_detectable)
      << without.decision.text;
  es.discrepancy = parse_discrepancy("peak 0.1 0.01", "run.prm: Ensemble/discrepancy");
  ASSERT_EQ(es.discrepancy.size(), 1u);
  const EnsembleDiagnosis with = diagnose_ensemble(lib, lab, es);
  EXPECT_EQ(with.decision.answer, Answer::no_effect_needed) << with.decision.text;
  const auto peak = static_cast<Eigen::Index>(std::find(lib.keys.begin(), lib.keys.end(), "peak @ 50 kPa") - lib.keys.begin());
  EXPECT_NEAR(with.offset(peak), 0.1 * lib.noise.mean(peak), 1e-12);
  gb_test::expect_input_error([] { parse_discrepancy("peak 0.1", "run.prm: Ensemble/discrepancy"); },
                              {"run.prm: Ensemble/discrepancy: 'peak 0.1' is not 'feature offset sd'"});
  gb_test::expect_input_error([] { parse_discrepancy("peek 0.1 0.02", "run.prm: Ensemble/discrepancy"); },
                              {"run.prm: Ensemble/discrepancy: unknown feature 'peek'. known: initial_stiffness, peak,"});
  gb_test::expect_input_error([] { parse_discrepancy("peak 0.1 -0.02", "run.prm: Ensemble/discrepancy"); },
                              {"peak: offset 0.1 and sd -0.02: the offset must exceed -1 and the sd be at least 0"});
}

// A reference model (issue 13, items 10 and 11): the analytic model with its peak and residual
// 2 kPa higher stands for a larger specimen. Its 8 baseline seeds give the offset (2 kPa within
// 3 standard errors of the 8-seed mean, 0.3 / sqrt(8) + 0.3 / sqrt(20) = 0.17 kPa), and lab data
// at the reference baseline need no effect once the library is corrected; uncorrected they are
// attributed.
TEST(DiagnosisEnsemble, AReferenceModelCorrectsTheLibraryByItsBaselineOffset) {
  EnsembleSettings es;
  EnsembleLibrary lib = plate_and_lateral_library(es);
  const EnsembleLibrary plain = lib;
  std::ostringstream log;
  AnalyticRunner reference;
  reference.peak_shift = 2.0;
  correct_to_reference(lib, "larger.prm", 8, reference, log);
  const auto key = [&](const std::string& k) {
    return static_cast<Eigen::Index>(std::find(lib.keys.begin(), lib.keys.end(), k) - lib.keys.begin());
  };
  EXPECT_EQ(lib.reference_seeds, 8u);
  EXPECT_NEAR(lib.reference_offset(key("peak @ 50 kPa")), 2.0, 3 * 0.17);
  EXPECT_NEAR(lib.reference_offset(key("residual @ 50 kPa")), 2.0, 3 * 0.17);
  EXPECT_NEAR(std::sqrt(lib.reference_variance(key("peak @ 50 kPa"))), 0.3 * std::sqrt(1.0 / 8 + 1.0 / 20), 0.1);
  // Lab data: the reference model's baseline means (the offset added to the library's mean).
  const auto lab = lab_at_baseline(
      lib, [](const std::string&) { return 1.0; },
      [](const std::string& f) { return f == "peak" || f == "residual" ? 2.0 : 0.0; });
  const EnsembleDiagnosis corrected = diagnose_ensemble(lib, lab, es);
  EXPECT_EQ(corrected.decision.answer, Answer::no_effect_needed) << corrected.decision.text;
  const EnsembleDiagnosis uncorrected = diagnose_ensemble(plain, lab, es);
  EXPECT_TRUE(uncorrected.decision.answer == Answer::one_effect || uncorrected.decision.answer == Answer::set)
      << uncorrected.decision.text;
}

// Multi-fidelity beyond a constant offset (issue 13, item 10): a reference model in which the
// plate friction shifts the peak and the residual half as far (5 kPa per unit, the library 10)
// and the lateral compliance as in the library. Paired reference runs of each effect on 6 of
// the 8 reference seeds give rho: the plate's within 3 sd of 0.5 (sd below 0.15), the lateral's
// within 3 sd of 1. Lab data at the reference's plate friction 0.4 (the reference ensemble's own
// emulator there): with the scale the diagnosis names the plate friction with 0.4 inside its
// 90 % interval; with the constant offset alone the interval lies below 0.4 (it reads the half
// shift as half the friction).
TEST(DiagnosisEnsemble, AReferenceScalePerEffectCarriesTheLibraryToAModelWhereAnEffectIsWeaker) {
  EnsembleSettings es;
  EnsembleLibrary lib = plate_and_lateral_library(es);
  EnsembleLibrary offset_only = lib;
  AnalyticRunner reference;
  reference.plate_scale = 0.5;
  std::ostringstream log;
  correct_to_reference(lib, "larger.prm", 8, reference, log, 6);
  correct_to_reference(offset_only, "larger.prm", 8, reference, log, 0);
  ASSERT_EQ(lib.reference_scale.size(), 2u) << log.str();
  EXPECT_TRUE(offset_only.reference_scale.empty());
  const auto& plate = lib.reference_scale[0];
  const auto& lateral = lib.reference_scale[1];
  EXPECT_EQ(plate.pairs, 6u);
  EXPECT_NEAR(plate.magnitude, 0.5, 1e-12) << log.str();  // the largest shift: the top of the prior
  EXPECT_LT(plate.rho_sd.at(0), 0.15) << log.str();
  EXPECT_NEAR(plate.rho.at(0), 0.5, 3 * plate.rho_sd.at(0)) << log.str();
  EXPECT_NEAR(lateral.rho.at(0), 1.0, 3 * lateral.rho_sd.at(0)) << log.str();
  // Lab data: the reference model's own ensemble at plate friction 0.4.
  const std::vector<Effect> effects = {make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                                       make_effect("lateral", "Box/lateral", 0.1, 1.0, false)};
  const EnsembleLibrary truth = build_ensemble_library(all_feature_keys({50}), {50}, effects, analytic_features(),
                                                       analytic_noise(), es, reference, log);
  const Eigen::VectorXd at = truth.predict(0, truth.effects[0]->to_unit(0.4)).mean;
  std::vector<Target> lab;
  for (std::size_t k = 0; k < truth.keys.size(); ++k) {
    Target t;
    t.normal_stress_kPa = 50;
    t.feature = truth.keys[k].substr(0, truth.keys[k].find(" @ "));
    t.mean = at(static_cast<Eigen::Index>(k));
    t.n = 3;
    lab.push_back(t);
  }
  auto interval = [&](const EnsembleDiagnosis& d) {
    const auto& f = d.decision.fits.at(0);
    return std::make_pair(lib.effects[0]->from_unit(f.u_low), lib.effects[0]->from_unit(f.u_high));
  };
  const EnsembleDiagnosis scaled = diagnose_ensemble(lib, lab, es);
  ASSERT_EQ(scaled.decision.answer, Answer::one_effect) << scaled.decision.text;
  EXPECT_EQ(scaled.decision.set, std::vector<std::string>{"plate_friction"}) << scaled.decision.text;
  const auto [lo, hi] = interval(scaled);
  EXPECT_LE(lo, 0.4) << scaled.decision.text;
  EXPECT_GE(hi, 0.4) << scaled.decision.text;
  const EnsembleDiagnosis plain = diagnose_ensemble(offset_only, lab, es);
  ASSERT_EQ(plain.decision.fits.at(0).effect, "plate_friction") << plain.decision.text;
  EXPECT_LT(interval(plain).second, 0.4) << plain.decision.text;
  // More effect seeds than baseline seeds: refused.
  gb_test::expect_input_error([&] { correct_to_reference(offset_only, "larger.prm", 4, reference, log, 5); },
                              {"the reference model larger.prm: 5 effect seeds, more than its 4 baseline seeds"});
}

// Cap tilt and whole-curve components as observables, and the realised shrink, on the analytic
// model: "eccentric" moves only the cap tilt (0.002 rad per unit against a seed sd of
// 0.0003 rad), so it is detectable when the lab records the tilt and not otherwise.
TEST(DiagnosisEnsemble, CapTiltAndCurveComponentsAsObservablesWithTheRealisedShrink) {
  const std::vector<Effect> effects = {make_effect("plate_friction", "Material plate/friction", 0.05, 0.5, false),
                                       make_effect("lateral", "Box/lateral", 0.1, 1.0, false),
                                       make_effect("eccentric", "Cap/eccentricity", 0.0, 1.0, false)};
  const FeatureSettings fs = analytic_features();
  MeasurementNoise noise = analytic_noise();
  noise.tilt_rad = 1e-4;
  const std::string d = temp_dir("ensemble_tilt");
  const std::string list = write(d, "cases.csv",
                                 "eccentric, 0.8, 401 402 403, 50, 0.1, 0.001\n"
                                 "plate_friction, 0.4, 411 412 413, 50, 0.1, 0.001\n"
                                 "none, -, 421 422 423, 50, 0.1, 0.001\n");
  std::ostringstream log;
  AnalyticRunner runner;
  auto run = [&](bool tilt, const std::string& out) {
    EnsembleSettings es;
    es.tilt = tilt;
    const EnsembleLibrary lib = build_ensemble_library(all_feature_keys({50}, tilt), {50}, effects, fs, noise, es, runner, log);
    // 10 features (+ 2 tilt features) and 3 components at the one stress.
    EXPECT_EQ(lib.keys.size(), (tilt ? 12u : 10u) + 3u);
    EXPECT_EQ(lib.keys.back(), "pc3 @ 50 kPa");
    EXPECT_GT(lib.bases.at(0).explained, 0.5);
    std::vector<EnsembleBlindCase> cases;
    for (const auto& c : read_blind_case_list(list, effects, {50})) cases.emplace_back(), cases.back().truth = c;
    const EnsembleBlindScores s = run_blind_ensemble(cases, lib, effects, fs, es, runner, d + "/" + out, log);
    return std::make_pair(cases, s);
  };
  const auto [with, sw] = run(true, "with_tilt");
  const std::string tw = ensemble_blind_markdown(with, sw);
  EXPECT_TRUE(with[0].detectable) << tw;
  EXPECT_EQ(with[0].answer, Answer::one_effect) << tw;
  EXPECT_EQ(with[0].set, std::vector<std::string>{"eccentric"}) << tw;
  EXPECT_EQ(with[1].set, std::vector<std::string>{"plate_friction"}) << tw;
  EXPECT_FALSE(with[2].answer == Answer::one_effect || with[2].answer == Answer::set) << tw;
  // The synthetic lab files carry the tilt column.
  std::ifstream lab(d + "/with_tilt/case_01/lab_1_50kPa.csv");
  std::string head;
  std::getline(lab, head);
  EXPECT_NE(head.find(",cap_tilt_rad"), std::string::npos) << head;
  // Realised shrink on 8 paired seeds for both attributions: within 3 combined standard errors
  // of the predicted one, and a positive standard error.
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(with[k].shrink) << tw;
    const ShrinkEstimate& r = *with[k].shrink;
    EXPECT_EQ(r.seeds, 8u);
    EXPECT_GT(r.realised_se, 0.0);
    EXPECT_GT(r.predicted, 0.0);
    EXPECT_LT(std::abs(r.realised - r.predicted), 3 * std::hypot(r.realised_se, r.predicted_se) + 0.15 * r.predicted)
        << k << ": realised " << r.realised << " +- " << r.realised_se << ", predicted " << r.predicted << " +- "
        << r.predicted_se;
  }
  EXPECT_FALSE(with[2].shrink);
  // Without the tilt the eccentric case moves no observable by 2 replicate sd: not detectable,
  // and not attributed.
  const auto [without, so] = run(false, "without_tilt");
  const std::string to = ensemble_blind_markdown(without, so);
  EXPECT_FALSE(without[0].detectable) << to;
  EXPECT_LT(without[0].shift_sd, 2.0) << to;
  EXPECT_FALSE(without[0].answer == Answer::one_effect && without[0].set == std::vector<std::string>{"eccentric"}) << to;
}

TEST(DiagnosisLab, TiltColumnInOtherUnitsOrUnderAnotherNameIsRefused) {
  const std::string d = temp_dir("tilt_lab");
  auto curve = [&](const std::string& name, const std::string& col, double scale) {
    std::ostringstream o;
    o << "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm," << col << "\n";
    for (int i = 0; i <= 20; ++i) o << 0.1 * i << "," << 10 + i << "," << 0.001 * i << "," << scale * 0.0001 * i << "\n";
    return write(d, name, o.str());
  };
  auto error = [&](const std::vector<std::string>& files) {
    try {
      read_lab_groups(files, {50});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // 0.1 mrad per row up to 2 mrad: in radians, accepted, with its two tilt targets.
  const std::string ok = curve("ok.csv", "cap_tilt_rad", 1.0);
  const auto groups = read_lab_groups({ok, ok}, {50});
  ASSERT_EQ(groups.at(0).tilt_rad.at(0).size(), 21u);
  const auto t = targets_from_curves(groups, FeatureSettings{}, MeasurementNoise{});
  const auto it = std::find_if(t.begin(), t.end(), [](const Target& x) { return x.feature == "final_tilt"; });
  ASSERT_NE(it, t.end());
  EXPECT_EQ(it->key(), "final_tilt @ 50 kPa");
  EXPECT_NEAR(it->mean, 0.0015, 1e-12);  // mean over the last 1 mm of a ramp to 0.002 rad
  EXPECT_EQ(feature_unit("final_tilt"), "rad");
  // The same record in mrad (up to 2): refused as not radians, the row and the conversion named.
  EXPECT_NE(error({curve("mrad.csv", "cap_tilt_rad", 1000.0)})
                .find("mrad.csv: cap_tilt_rad = 0.3 at data row 4 is not a tilt in radians (|tilt| <= 0.2 rad expected); "
                      "if it was recorded in mrad divide by 1000"),
            std::string::npos)
      << error({curve("mrad.csv", "cap_tilt_rad", 1000.0)});
  EXPECT_NE(error({curve("deg.csv", "cap_tilt_deg", 57.3)}).find("deg.csv: column 'cap_tilt_deg': a cap tilt is read from the column 'cap_tilt_rad' only, in radians, positive when"),
            std::string::npos);
  EXPECT_NE(error({ok, write(d, "plain.csv", "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n0,0,0\n1,1,0\n2,2,0\n")})
                .find("plain.csv: has no cap_tilt_rad column, unlike its replicate"),
            std::string::npos);
}

// A stand-in direct_shear in d: writes an empty specimen.ckpt and `shear_csv` (printf text) as
// shear.csv into the run's output folder.
std::string fake_direct_shear(const std::string& d, const std::string& shear_csv) {
  const std::string exe = write(d, "fake_direct_shear.sh",
                                "#!/bin/sh\n"
                                "folder=$(grep 'set folder' \"$1\" | tail -n 1 | sed 's/.*= *//')\n"
                                "mkdir -p \"$folder\"\n"
                                ": > \"$folder/specimen.ckpt\"\n"
                                "printf '" + shear_csv + "' > \"$folder/shear.csv\"\n");
  fs::permissions(exe, fs::perms::owner_all);
  return exe;
}

// The process runner returns shear.csv's cap_tilt_y_rad (the tilt in the shear plane) as the
// curve's cap_tilt_rad, not cap_tilt_x_rad. A stand-in executable writes the run's shear.csv.
TEST(DiagnosisRunner, ReturnsTheTiltInTheShearPlaneFromShearCsv) {
  const std::string d = temp_dir("runner_tilt");
  const std::string exe = fake_direct_shear(d,
                                            "step,shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,"
                                            "cap_tilt_x_rad,cap_tilt_y_rad\\n1,0,0,0,0.5,0.001\\n2,1,10,0.01,0.5,0.002\\n"
                                            "3,2,12,0.02,0.5,0.003\\n");
  const std::string base = write(d, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  std::ostringstream log;
  ProcessRunner runner(exe, base, d + "/cache", 1, log);
  RunSpec r;
  const auto out = runner.run({r});
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(out[0]) << log.str();
  EXPECT_EQ(out[0]->shear_stress_kPa, (std::vector<double>{0, 10, 12}));
  EXPECT_EQ(out[0]->cap_tilt_rad, (std::vector<double>{0.001, 0.002, 0.003}));
  EXPECT_TRUE(std::isnan(out[0]->void_ratio)) << "no void_ratio column";
}

// The process runner returns the void ratio at the start of the shear (shear.csv's first row).
TEST(DiagnosisRunner, ReturnsTheVoidRatioAtTheStartOfTheShear) {
  const std::string d = temp_dir("runner_void_ratio");
  const std::string exe = fake_direct_shear(d,
                                            "step,shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,"
                                            "void_ratio\\n1,0,0,0,0.7493\\n2,1,10,0.01,0.7512\\n");
  const std::string base = write(d, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  std::ostringstream log;
  ProcessRunner runner(exe, base, d + "/cache", 1, log);
  const auto out = runner.run({RunSpec{}});
  ASSERT_TRUE(out[0]) << log.str();
  EXPECT_DOUBLE_EQ(out[0]->void_ratio, 0.7493);
}

// Diagnosis/ranks per simulation: each run starts as `mpirun -np N executable run.prm` (a
// stand-in mpirun first on PATH records its arguments and runs the rest), and a run on N ranks
// has its own cache key (another realisation), while the serial key is unchanged.
TEST(DiagnosisRunner, RanksPerSimulationLaunchUnderMpirunWithTheirOwnCacheKey) {
  const std::string d = temp_dir("runner_ranks");
  const std::string exe = fake_direct_shear(d,
                                            "step,shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\\n"
                                            "1,0,0,0\\n2,1,10,0.01\\n3,2,12,0.02\\n");
  const std::string bin = d + "/bin";
  fs::create_directories(bin);
  const std::string mpirun = write(bin, "mpirun",
                                   "#!/bin/sh\n"
                                   "echo \"$@\" >> " + d + "/mpirun_calls\n"
                                   "[ \"$1\" = -np ] || exit 3\n"
                                   "shift 2\n"
                                   "[ \"$1\" = --allow-run-as-root ] && shift\n"
                                   "exec \"$@\"\n");
  fs::permissions(mpirun, fs::perms::owner_all);
  const std::string base = write(d, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path ? old_path : "";
  setenv("PATH", (bin + ":" + saved).c_str(), 1);
  std::ostringstream log;
  ProcessRunner serial(exe, base, d + "/cache", 1, log), two(exe, base, d + "/cache", 1, log, 2);
  RunSpec r;
  r.seed = 7;
  const std::string text = serial.parameter_text(r, "");
  EXPECT_EQ(text, two.parameter_text(r, "")) << "the run's parameters are the same";
  EXPECT_NE(serial.cache_key(text), two.cache_key(text)) << "a 2-rank run is cached apart";
  const auto out = two.run({r});
  setenv("PATH", saved.c_str(), 1);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(out[0]) << log.str();
  EXPECT_EQ(out[0]->shear_stress_kPa, (std::vector<double>{0, 10, 12}));
  std::ifstream calls(d + "/mpirun_calls");
  std::string line;
  int n = 0;
  while (std::getline(calls, line)) {
    ++n;
    EXPECT_EQ(line.rfind("-np 2 ", 0), 0u) << line;
    EXPECT_NE(line.find(exe), std::string::npos) << line;
  }
  EXPECT_EQ(n, 2) << "the specimen and its shear run, each under mpirun";
  // Without an mpirun on PATH, ranks > 1 is refused by name.
  setenv("PATH", (d + "/nothing").c_str(), 1);
  try {
    ProcessRunner none(exe, base, d + "/cache", 1, log, 2);
    ADD_FAILURE() << "no mpirun on PATH was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Diagnosis/ranks per simulation = 2: no mpirun on PATH"), std::string::npos) << e.what();
  }
  setenv("PATH", saved.c_str(), 1);
}

// One preparation path (issue 13, item 2): a preparation-stage run is prepared by the same job
// as the baseline's specimen, with its settings added, and sheared from that specimen like a
// shear-stage run; its preparation text is the baseline's plus exactly those settings, so at
// the baseline's values it is the baseline's specimen entry for entry.
TEST(DiagnosisRunner, PreparationStageRunsGoThroughTheBaselinePreparationJob) {
  const std::string d = temp_dir("runner_prep");
  const std::string base = write(d, "base.prm", "subsection Preparation\n  set preparation friction = 0.0\nend\n");
  std::ostringstream log;
  ProcessRunner runner("/bin/true", base, d + "/cache", 1, log);
  RunSpec b;  // baseline, seed 3
  b.seed = 3;
  RunSpec shear = b;  // a shear-stage effect on the same seed
  shear.settings = {{"Material plate/friction", "0.2"}};
  RunSpec prep = b;  // a preparation-stage effect at the baseline's value
  prep.settings = {{"Preparation/preparation friction", "0"}};
  prep.own_preparation = true;
  std::vector<std::size_t> job_of;
  const auto jobs = runner.plan({b, shear, prep}, job_of);
  ASSERT_EQ(jobs.size(), 5u) << "two specimens (shared baseline, preparation-stage) and three shear runs";
  ASSERT_EQ(job_of.size(), 3u);
  const auto& jb = jobs[job_of[0]];
  const auto& js = jobs[job_of[1]];
  const auto& jp = jobs[job_of[2]];
  for (const auto* j : {&jb, &js, &jp}) {
    EXPECT_EQ(j->product, "shear.csv");
    ASSERT_LT(j->after, jobs.size());
    EXPECT_EQ(jobs[j->after].product, "specimen.ckpt");
    EXPECT_NE(j->text.find("set specimen = " + runner.folder_of(jobs[j->after]) + "/specimen.ckpt"), std::string::npos)
        << j->text;
  }
  EXPECT_EQ(jb.after, js.after) << "shear-stage runs shear the shared specimen";
  EXPECT_NE(jb.after, jp.after) << "a preparation-stage run prepares its own specimen";
  const std::string& tb = jobs[jb.after].text;
  const std::string& tp = jobs[jp.after].text;
  EXPECT_EQ(tp, tb + "subsection Preparation\n  set preparation friction = 0\nend\n")
      << "the preparation is the baseline's, plus the effect's settings";
  EXPECT_NE(tb.find("set displacement = 1e-5"), std::string::npos) << "stopped just after preparation";
  // The shear run of the preparation-stage effect differs from the baseline's shear run only by
  // the specimen it loads and the effect's settings.
  std::string sb = jb.text, sp = jp.text;
  const std::string spec_b = runner.folder_of(jobs[jb.after]), spec_p = runner.folder_of(jobs[jp.after]);
  sp.replace(sp.find(spec_p), spec_p.size(), spec_b);
  const std::string extra = "subsection Preparation\n  set preparation friction = 0\nend\n";
  sp.erase(sp.find(extra), extra.size());
  EXPECT_EQ(sp, sb);
}

// Result store: a diagnosis records its runs into a store; a second diagnosis with an empty
// cache takes them from the store without simulating anything (no specimen either), gets the
// same curves bit for bit, and simulates only what the store lacks. The store keeps only the
// columns a diagnosis reads, merges on write and refuses a file that is not a store.
TEST(DiagnosisRunner, ResultStoreServesRecordedRunsWithoutSimulating) {
  const std::string d = temp_dir("runner_store");
  const std::string exe = fake_direct_shear(d,
                                            "step,shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,"
                                            "kinetic_energy_J,void_ratio,cap_tilt_y_rad\\n1,0,0,0,9,0.7493,0.001\\n"
                                            "2,1,10.000000001,0.01,9,0.7512,0.002\\n");
  const std::string base = write(d, "base.prm", "subsection Box\n  set diameter = 0.02\nend\n");
  const std::string store = d + "/store.csv.gz";
  RunSpec a, b;
  b.seed = 2;
  b.settings = {{"Material plate/friction", "0.2"}};
  std::ostringstream log;
  std::vector<std::optional<SimCurve>> first;
  {
    ProcessRunner rec(exe, base, d + "/cache1", 1, log);
    rec.use_result_store(store, true);
    first = rec.run({a, b});
    EXPECT_EQ(rec.runs_started(), 4u) << "two specimens and two shear runs";
  }
  ASSERT_TRUE(first[0] && first[1]) << log.str();
  ResultStore s;
  s.read(store);
  ASSERT_EQ(s.size(), 2u) << "the two shear runs, not the specimens";
  // Keyed like the cache, which leaves out where the cache lies; only the stored columns, in
  // shear.csv's order, the text as it was written.
  std::vector<std::size_t> job_of;
  const std::string key_a = ProcessRunner(exe, base, d + "/elsewhere", 1, log).plan({a}, job_of).at(job_of.at(0)).hash;
  ASSERT_TRUE(s.has(key_a));
  // With what made it: the baseline's name and the run's parameters, paths written portably.
  EXPECT_EQ(s.run(key_a).baseline, "base.prm");
  EXPECT_NE(s.run(key_a).parameters.find("include @baseline\n"), std::string::npos) << s.run(key_a).parameters;
  EXPECT_NE(s.run(key_a).parameters.find("set specimen = @cache/"), std::string::npos) << s.run(key_a).parameters;
  EXPECT_EQ(s.run(key_a).parameters.find(d), std::string::npos) << "no path of this machine";
  EXPECT_EQ(s.text(key_a),
            "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,void_ratio,cap_tilt_y_rad\n"
            "0,0,0,0.7493,0.001\n1,10.000000001,0.01,0.7512,0.002\n");
  // A second diagnosis, empty cache, a stand-in that fails if it is ever started.
  ProcessRunner use("/bin/false", base, d + "/cache2", 1, log);
  use.use_result_store(store, false);
  const auto again = use.run({a, b});
  EXPECT_EQ(use.runs_started(), 0u) << "nothing simulated: " << log.str();
  EXPECT_EQ(use.runs_from_store(), 2u);
  ASSERT_TRUE(again[0] && again[1]) << log.str();
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(again[k]->shear_stress_kPa, first[k]->shear_stress_kPa);
    EXPECT_EQ(again[k]->vertical_mm, first[k]->vertical_mm);
    EXPECT_EQ(again[k]->cap_tilt_rad, first[k]->cap_tilt_rad);
    EXPECT_EQ(again[k]->void_ratio, first[k]->void_ratio);
  }
  EXPECT_TRUE(fs::exists(d + "/cache2/" + key_a + "/shear.csv")) << "written into the cache";
  // A run the store lacks is simulated (with its specimen), and recording merges it in.
  RunSpec c;
  c.seed = 3;
  ProcessRunner more(exe, base, d + "/cache3", 1, log);
  more.use_result_store(store, true);
  ASSERT_TRUE(more.run({a, c})[1]);
  EXPECT_EQ(more.runs_started(), 2u) << "the new run and its specimen only";
  ResultStore merged;
  merged.read(store);
  EXPECT_EQ(merged.size(), 3u);
  // Not a store, a truncated store, a missing one: refused by name.
  gb_test::expect_input_error([&] { ResultStore().read(base); }, {base + ": not a result store"});
  write(d, "cut.txt", "# diagnosis result store: x\nrun 0123456789abcdef\nshear_displacement_mm\n0\n");
  gb_test::expect_input_error([&] { ResultStore().read(d + "/cut.txt"); }, {"run 0123456789abcdef has no 'end' line"});
  gb_test::expect_input_error([&] { ProcessRunner("/bin/false", base, d + "/cache4", 1, log).use_result_store(d + "/none.gz", false); },
                     {d + "/none.gz: cannot open the result store"});
}

// The principal-component grid takes a lab curve whose last displacement is the ensemble's span
// rounded to the 9 digits a written file holds (2.00001551 against 2.000015515), and refuses
// one that ends short of it.
TEST(DiagnosisFeatures, ResampledCurveAcceptsTheSpanRoundedToNineDigits) {
  ShearCurve c;
  for (int i = 0; i <= 80; ++i) {
    c.displacement_mm.push_back(2.000015515 * i / 80.0);
    c.shear_stress_kPa.push_back(10.0 * i / 80.0);
    c.vertical_mm.push_back(0.0);
  }
  c.displacement_mm.back() = 2.00001551;
  const auto r = resampled_curve(c, 2.000015515, 40, 0.0);
  ASSERT_EQ(r.size(), 80u);
  EXPECT_NEAR(r[39], 10.0, 1e-6);
  EXPECT_NEAR(r[19], 5.0, 1e-6);
  // A stiffer run's curve ends closer to the target than the baseline's shortest.
  c.displacement_mm.back() = 2.000006082;
  EXPECT_NEAR(resampled_curve(c, 2.000065356, 40, 0.0)[39], 10.0, 1e-6);
  c.displacement_mm.back() = 1.99;
  EXPECT_THROW(resampled_curve(c, 2.000015515, 40, 0.0), InputError);
}

}  // namespace
