#pragma once
// Sim-to-real gap diagnosis: where a simulated direct shear curve departs from laboratory
// replicates (curve features and pointwise band, in units of lab scatter), which unmodelled
// effect of a library closes the gap when it is added and calibrated, and how far the gap
// shrinks. See docs/diagnosis.md for the method and its assumptions.
//
// This header knows nothing of how simulations are run: the driver (analysis/diagnosis_run.h)
// asks a SimulationRunner for curves.
#include <cstddef>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/shear_curve.h"  // ShearCurve, InputError

namespace analysis {

// ---------------------------------------------------------------------------------------------
// Curve features
// ---------------------------------------------------------------------------------------------

struct FeatureSettings {
  double stiffness_window_mm = 0.2;  // initial stiffness: slope over [0, window]
  double residual_window_mm = 1.0;   // residual: mean over the last window
  double dilation_window_mm = 0.5;   // dilation rate: chord slope over this width
  double smoothing_mm = 0.1;         // moving-average width applied before the features
};

// Names, in order, of the features of one curve (units in feature_unit()):
//   initial_stiffness        kPa/mm   least-squares slope of stress over [0, stiffness window]
//   peak                     kPa      maximum of the smoothed stress
//   displacement_at_peak     mm
//   softening_drop           kPa      peak minus the final (smoothed) stress
//   softening_slope          kPa/mm   least-squares slope of stress after the peak (0 if the
//                                     peak is at the end)
//   residual                 kPa      mean stress over the last residual window
//   max_contraction          mm       largest downward cap movement (>= 0)
//   displacement_at_max_contraction mm
//   max_dilation_rate        -        largest chord slope d(vertical)/d(shear) over the
//                                     dilation window
//   total_dilation           mm       final vertical displacement minus the lowest one
const std::vector<std::string>& curve_feature_names();
std::string feature_unit(const std::string& feature);
// Whether a feature is read from the vertical displacement (needs that column).
bool is_vertical_feature(const std::string& feature);

// Cap tilt, an optional laboratory observable (docs/diagnosis.md, "Cap tilt"). The lab column is
// kTiltColumn, in radians, the rotation of the cap in the shear plane (about the horizontal axis
// normal to the shear direction), positive when the cap's edge on the side toward which the
// lower box moves (relative to the upper box) goes down and the opposite edge rises; from two
// gauges a distance L apart along the shear direction, (v_trailing - v_leading) / L with v
// upward. It is the simulation's cap_tilt_y_rad (lab/direct_shear.cc: the lower ring moves
// along +x, and a positive rotation about +y lowers the cap's +x edge).
inline constexpr const char* kTiltColumn = "cap_tilt_rad";
// Largest |tilt| accepted as radians: 0.2 rad (11.5 degrees) would tip a cap off any direct
// shear specimen; larger values are mrad or degrees.
constexpr double kMaxTiltRad = 0.2;
// Tilt features (rad):
//   tilt_at_peak  the (smoothed) tilt at the displacement of the stress peak
//   final_tilt    mean tilt over the last residual window
const std::vector<std::string>& tilt_feature_names();
bool is_tilt_feature(const std::string& feature);
// Tilt features of a curve with its tilt record (same samples), in the order of
// tilt_feature_names(). Throws InputError when the lengths differ.
std::vector<double> tilt_feature_values(const ShearCurve& curve, const std::vector<double>& tilt_rad,
                                        const FeatureSettings& s);

// Principal-component observables "pc1", "pc2", ...: whitened scores of the resampled curve
// (analysis/stochastic.h, fit_curve_basis). Their unit is 1 (a baseline-seed sd).
bool is_pc_feature(const std::string& feature);
std::string pc_feature_name(std::size_t k);  // "pc1" for k = 0
// Default number of components per normal stress, and the grid of the resampled curves.
constexpr std::size_t kDefaultPrincipalComponents = 3;
constexpr std::size_t kCurveGridPoints = 40;
// The smoothed stress and vertical displacement of a curve at x_g = span g / points,
// g = 1 .. points (stress values first, then vertical). Throws InputError when the curve ends
// before span (by more than 1 part in 10^6, the rounding of a written file) or has no vertical
// column.
std::vector<double> resampled_curve(const ShearCurve& curve, double span_mm, std::size_t points, double smoothing_mm);

// Features of one curve, in the order of curve_feature_names(). Vertical features are NaN when
// the curve has no vertical column. Throws InputError when the curve is shorter than the
// stiffness and residual windows or has fewer than 3 samples.
std::vector<double> curve_feature_values(const ShearCurve& curve, const FeatureSettings& s);

// Moving average of y over a window of width w in x (centred, truncated at the ends).
std::vector<double> moving_average(const std::vector<double>& x, const std::vector<double>& y, double w);

// ---------------------------------------------------------------------------------------------
// Laboratory data: replicate curves and table rows, turned into targets
// ---------------------------------------------------------------------------------------------

// Stated measurement noise, used where too few replicates give no scatter, and as a floor of
// the scatter (a feature cannot be known better than its instrument).
struct MeasurementNoise {
  double stress_kPa = 0.5;   // load cell, one standard deviation
  double vertical_mm = 0.005;  // displacement transducer
  double horizontal_mm = 0.01;  // resolution of displacement positions (peak location, ...)
  double tilt_rad = 1e-4;      // cap tilt (two 0.005 mm gauges about 70 mm apart: sqrt(2) 0.005 / 70)
  std::size_t min_replicates = 3;  // fewer: the scatter is the stated noise alone
};

// The instrument floor of a feature's scatter (one standard deviation in the feature's unit):
// the load-cell noise for stresses, divided by the window for slopes, the transducer noise for
// vertical features, the smoothing width or resolution for positions; 0 for phi_peak.
double noise_floor(const std::string& feature, const MeasurementNoise& noise, const FeatureSettings& fs);

// One replicate group at one normal stress.
struct LabGroup {
  double normal_stress_kPa = 0.0;
  std::vector<std::string> files;
  std::vector<ShearCurve> curves;
  std::vector<std::vector<double>> tilt_rad;  // per curve: its cap_tilt_rad column (empty: none)
};

// Reads lab curves: columns shear_displacement_mm, shear_stress_kPa, vertical_displacement_mm
// (the last optional), optionally normal_stress_kPa and optionally cap_tilt_rad (kTiltColumn).
// A tilt column in other units or under another name (cap_tilt_mrad, cap_tilt_deg, tilt, ...)
// is refused naming the one accepted; so is a value above kMaxTiltRad in magnitude (not
// radians), and a tilt column in some replicates of a group but not others. declared_kPa holds one normal stress
// for all files or one per file. A file's normal_stress_kPa column, where present, must agree
// with its declared stress within 5 %. Files are grouped by declared stress (replicates).
// Throws InputError naming the file and line for missing columns, non-numeric values or a
// non-increasing displacement, and naming both files for replicates at mismatched stresses.
std::vector<LabGroup> read_lab_groups(const std::vector<std::string>& files,
                                      const std::vector<double>& declared_kPa);

// Mean and scatter of one quantity that a simulation is compared with.
struct Target {
  double normal_stress_kPa = 0.0;  // 0 for quantities across stresses (phi')
  std::string feature;             // a curve feature name, or "phi_peak" (degrees)
  double mean = 0.0;
  double sd = 0.0;                 // lab scatter (standard deviation)
  std::size_t n = 0;               // replicates behind mean and sd (0: a stated range)
  std::string scatter_source;      // "replicates", "stated noise", "table range"
  std::string key() const;         // e.g. "peak @ 50 kPa"
};

// Targets from replicate curves: per feature, the replicate mean, and the sample standard
// deviation floored at the instrument noise of that feature; with fewer than
// noise.min_replicates replicates the stated noise alone (scatter_source says which).
std::vector<Target> targets_from_curves(const std::vector<LabGroup>& groups, const FeatureSettings& fs,
                                        const MeasurementNoise& noise);

// One direct-observation qualitative finding, e.g. "the lab contracted more than the DEM".
struct DirectionalFinding {
  std::string feature;  // curve feature
  int sign = +1;        // +1: the lab value is larger than the simulated one; -1: smaller
  std::string text;     // as stated by the source
};

// ---------------------------------------------------------------------------------------------
// Gaps
// ---------------------------------------------------------------------------------------------

// The simulated values for a set of targets, keyed by Target::key().
using FeatureMap = std::map<std::string, double>;

// Builds a FeatureMap from per-stress curve features, followed by the tilt features where the
// vectors are longer (and phi' from the peaks by a Mohr-Coulomb fit through the origin when
// there are two or more stresses).
FeatureMap feature_map(const std::vector<std::pair<double, std::vector<double>>>& per_stress);

struct GapReport {
  std::vector<double> z;  // (sim - lab mean) / lab sd, per target; NaN where the sim lacks it
  double overall = 0.0;   // root mean square of the finite z: the overall discrepancy
  double chi2 = 0.0;      // sum of z^2 / (1 + 1 / n): one realisation against a lab mean
  std::size_t used = 0;   // targets with a finite z
};
GapReport gaps(const std::vector<Target>& targets, const FeatureMap& sim);

// Displacement intervals (mm) where the simulated curve leaves the replicate band
// (mean +- k sd, pointwise; sd floored at the stated noise) of one group.
struct BandExit {
  std::string quantity;  // "shear stress" or "vertical displacement"
  double from_mm, to_mm;
  double worst_z;  // largest |sim - mean| / sd inside
};
std::vector<BandExit> band_exits(const LabGroup& lab, const ShearCurve& sim, const MeasurementNoise& noise,
                                 double k = 2.0, double smoothing_mm = 0.1);

// ---------------------------------------------------------------------------------------------
// Effect library
// ---------------------------------------------------------------------------------------------

// One unmodelled effect: a named, parameterised extension of the baseline scenario. Its
// magnitude is the value of one scenario parameter; extra fixed settings switch it on.
struct Effect {
  std::string name;
  std::string description;
  std::string parameter;  // "Subsection/entry" of the scenario's .prm, e.g. "Cap/tilt stiffness"
  std::string unit;
  double prior_low = 0.0, prior_high = 0.0;  // prior range of the magnitude
  double bound_low = -std::numeric_limits<double>::infinity();  // physical bounds
  double bound_high = std::numeric_limits<double>::infinity();
  bool log_scale = false;              // prior uniform in log(magnitude)
  bool preparation = false;            // the effect acts during specimen preparation
  std::optional<double> baseline_value;  // the parameter's value in the baseline, if in range
  std::vector<std::pair<std::string, std::string>> settings;  // fixed "Subsection/entry" = value
  // A prior on the void-ratio shift Delta e that the control reaches ("prior void ratio = low,
  // high"; preparation-stage effects of the ensemble method, issue 13 item 5): uniform on
  // Delta e in [low, high] instead of uniform on the control. The seed ensemble measures the
  // map from Delta e to the control (set_void_ratio_map); until it is set the unit scale is the
  // control's ('prior' then spans the design).
  std::optional<std::pair<double, double>> void_ratio_prior;
  // Knots of that map: unit position on the Delta e prior (map_unit, monotone) of each control
  // position (map_control, increasing); linear between knots and beyond the end ones. Empty:
  // the unit scale is the control's.
  std::vector<double> map_unit, map_control;

  // Position in [0, 1] of a magnitude on the prior scale, and back (on the Delta e prior once
  // its map is set).
  double to_unit(double m) const;
  double from_unit(double u) const;
  // The control's own unit position of a magnitude (the design's scale), and back.
  double control_to_unit(double m) const;
  double control_from_unit(double u) const;
  bool on_void_ratio_scale() const { return void_ratio_prior && !map_unit.empty(); }
  // Delta e at a unit position on the Delta e prior (NaN without a mapped void-ratio prior).
  double void_ratio_shift(double u) const;
  std::string format(double m) const;  // "12.3 N m/rad", "0.21 (Delta e +0.031)"
  std::string prior_text() const;      // "0 - 0.3", "Delta e -0.03 to +0.03 (Preparation/... 0 - 0.5)"
};

// Sets the map of an effect's void-ratio prior from its design: control unit positions u
// (increasing) and the mean void-ratio shift their runs reached. Throws InputError when the
// effect has no void-ratio prior, when the shifts are not strictly monotone in the control (the
// map would not be one to one), or when the prior [low, high] is not inside the range they
// reached (the design cannot express it: widen the control's 'prior').
void set_void_ratio_map(Effect& e, const std::vector<double>& u, const std::vector<double>& shift);

// Reads an effect library (format in docs/diagnosis.md): blocks "effect NAME ... end" with
// lines "key = value". Throws InputError naming the file and line for an unknown key, a
// missing parameter or prior, a prior outside the physical bounds, a log prior that is not
// positive, or a duplicate name.
std::vector<Effect> read_effect_library(const std::string& path);

// The effects named in names (all of them if names is empty). Throws InputError for an unknown
// name, listing the known ones.
std::vector<Effect> select_effects(const std::vector<Effect>& library, const std::vector<std::string>& names,
                                   const std::string& where);

// ---------------------------------------------------------------------------------------------
// Calibration, ranking and explanation
// ---------------------------------------------------------------------------------------------

// Simulated features of one effect at grid magnitudes.
struct EffectScan {
  const Effect* effect = nullptr;
  std::vector<double> magnitudes;  // increasing on the prior scale
  std::vector<FeatureMap> features;  // per magnitude; a failed run is an empty map
};

struct Calibration {
  std::string effect;
  double magnitude = 0.0;                 // best magnitude
  double low = 0.0, high = 0.0;           // interval where chi2 <= chi2_min + 1
  bool at_prior_edge = false;             // the best value sits on a prior bound
  FeatureMap predicted;                   // interpolated features at the best magnitude
  GapReport after;                        // predicted gaps at the best magnitude
  double weight = 0.0;                    // relative likelihood among the candidates
  double closed_fraction = 0.0;           // 1 - overall_after / overall_before
  bool flat = false;                      // the features hardly move over the prior
};

// Calibrates one effect: the features are interpolated linearly on the prior scale between
// grid magnitudes (failed runs skipped) and the magnitude minimising chi2 is searched on a
// fine grid. Requires at least two successful grid runs; otherwise the calibration is empty.
std::optional<Calibration> calibrate(const EffectScan& scan, const std::vector<Target>& targets,
                                     const GapReport& before);

struct Diagnosis {
  std::vector<Target> targets;
  FeatureMap baseline;
  GapReport before;
  std::vector<Calibration> ranking;  // best first
  double none_weight = 0.0;          // relative likelihood of "no effect"
  std::string best;                  // effect name, or "none"
  std::string verdict;               // one paragraph in words
  std::vector<std::string> explanation;  // sentences from the best effect's signature
};

// Ranks calibrated effects by Akaike-type weights exp(-(chi2 + p) / 2), p = 0 for "no effect"
// and, per calibrated parameter, the chi-square(1) quantile exceeded with probability
// 5 % / (number of effects) (a Bonferroni penalty), and writes the verdict: the best effect, "no single effect
// explains it" when the best closes less than half the gap and leaves more than 2 sd overall,
// "not identifiable: A and B are confounded" when the second has more than a third of the
// first's weight, or "no effect needed" when the baseline is within the scatter.
Diagnosis rank_effects(const std::vector<Target>& targets, const FeatureMap& baseline,
                       std::vector<Calibration> calibrations, const std::vector<EffectScan>& scans);

}  // namespace analysis
