#include "analysis/diagnosis.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>

#include "analysis/csv_fields.h"
#include "analysis/mohr_coulomb.h"
#include "io/number_format.h"

namespace analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double v, int digits = 3) { return dem::format_number(v, digits); }

// Least-squares slope of y on x over the samples with lo <= x <= hi; NaN if fewer than two
// distinct x.
double slope(const std::vector<double>& x, const std::vector<double>& y, double lo, double hi) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i] >= lo && x[i] <= hi) {
      sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
      ++n;
    }
  const double d = n * sxx - sx * sx;
  if (n < 2 || d <= 1e-300) return kNaN;
  return (n * sxy - sx * sy) / d;
}

// Linear interpolation of y(x) at q, clamped to the ends; x non-decreasing.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double q) {
  if (q <= x.front()) return y.front();
  if (q >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), q);
  const std::size_t j = static_cast<std::size_t>(it - x.begin());
  const double x0 = x[j - 1], x1 = x[j];
  return x1 > x0 ? y[j - 1] + (y[j] - y[j - 1]) * (q - x0) / (x1 - x0) : y[j];
}

double mean_of(const std::vector<double>& v) {
  return v.empty() ? kNaN : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double sample_sd(const std::vector<double>& v) {
  if (v.size() < 2) return kNaN;
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

}  // namespace

// The instrument floor of a feature's scatter.
double noise_floor(const std::string& f, const MeasurementNoise& n, const FeatureSettings& fs) {
  if (f == "peak" || f == "residual" || f == "softening_drop") return n.stress_kPa;
  if (f == "initial_stiffness") return n.stress_kPa / fs.stiffness_window_mm;
  if (f == "softening_slope") return n.stress_kPa / fs.residual_window_mm;
  if (f == "displacement_at_peak" || f == "displacement_at_max_contraction")
    return std::max(n.horizontal_mm, fs.smoothing_mm);
  if (f == "max_contraction" || f == "total_dilation") return n.vertical_mm;
  if (f == "max_dilation_rate") return std::sqrt(2.0) * n.vertical_mm / fs.dilation_window_mm;
  if (is_tilt_feature(f)) return n.tilt_rad;
  return 0.0;
}

namespace {

// Upper quantile of chi-square with one degree of freedom: t with P(chi2_1 > t) = p, from the
// normal quantile (chi2_1 = Z^2) by bisection on erfc.
double chi2_1_quantile(double p) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 100; ++i) {
    const double t = 0.5 * (lo + hi);
    (std::erfc(std::sqrt(0.5 * t)) > p ? lo : hi) = t;
  }
  return 0.5 * (lo + hi);
}

std::vector<std::string> header_of(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the lab curve file");
  std::string line;
  std::size_t no = 0;
  std::vector<std::string_view> f;
  while (std::getline(in, line)) {
    ++no;
    if (csv::data_fields(line, no, f)) {
      std::vector<std::string> h;
      for (auto s : f) h.emplace_back(s);
      return h;
    }
  }
  throw InputError(path + ": no header line");
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const std::vector<std::string>& curve_feature_names() {
  static const std::vector<std::string> names{
      "initial_stiffness", "peak",           "displacement_at_peak", "softening_drop",
      "softening_slope",   "residual",       "max_contraction",      "displacement_at_max_contraction",
      "max_dilation_rate", "total_dilation"};
  return names;
}

std::string feature_unit(const std::string& f) {
  if (f == "initial_stiffness" || f == "softening_slope") return "kPa/mm";
  if (f == "peak" || f == "softening_drop" || f == "residual") return "kPa";
  if (f == "max_dilation_rate") return "-";
  if (is_tilt_feature(f)) return "rad";
  if (is_pc_feature(f)) return "baseline sd";
  if (f == "phi_peak") return "deg";
  return "mm";
}

bool is_vertical_feature(const std::string& f) {
  return f == "max_contraction" || f == "displacement_at_max_contraction" || f == "max_dilation_rate" ||
         f == "total_dilation";
}

const std::vector<std::string>& tilt_feature_names() {
  static const std::vector<std::string> names{"tilt_at_peak", "final_tilt"};
  return names;
}

bool is_tilt_feature(const std::string& f) { return f == "tilt_at_peak" || f == "final_tilt"; }

bool is_pc_feature(const std::string& f) {
  return f.size() > 2 && f.compare(0, 2, "pc") == 0 && f.find_first_not_of("0123456789", 2) == std::string::npos;
}

std::string pc_feature_name(std::size_t k) { return "pc" + std::to_string(k + 1); }

std::vector<double> tilt_feature_values(const ShearCurve& c, const std::vector<double>& tilt, const FeatureSettings& s) {
  const auto& x = c.displacement_mm;
  if (tilt.size() != x.size() || x.size() < 3)
    throw InputError("a tilt record of " + std::to_string(tilt.size()) + " samples for a curve of " +
                     std::to_string(x.size()));
  const auto tau = moving_average(x, c.shear_stress_kPa, s.smoothing_mm);
  const auto th = moving_average(x, tilt, s.smoothing_mm);
  const std::size_t ip = static_cast<std::size_t>(std::max_element(tau.begin(), tau.end()) - tau.begin());
  std::vector<double> tail;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i] >= x.back() - s.residual_window_mm) tail.push_back(tilt[i]);
  return {th[ip], mean_of(tail)};
}

std::vector<double> resampled_curve(const ShearCurve& c, double span, std::size_t points, double smoothing) {
  const auto& x = c.displacement_mm;
  // A run stops within a time step of its shear displacement, and a curve written with fewer
  // digits (the blind harness writes 9) may end short of the span by its rounding: a run with a
  // smaller time step (stiffer particles) ends closer to the target than the baseline's
  // shortest (2.000006 against 2.000065 mm at E = 2 GPa on blind_tiny.prm). 1 part in 10^3 of
  // the span is allowed (2 um at 2 mm, a tenth of a record interval); the grid's last point
  // then takes the curve's last value.
  if (x.size() < 2 || x.back() < span * (1.0 - 1e-3))
    throw InputError("a curve ending at " + fmt(x.empty() ? 0.0 : x.back()) + " mm is shorter than the " + fmt(span) +
                     " mm of the principal-component grid (the baseline ensemble's common span)");
  if (c.vertical_mm.size() != x.size())
    throw InputError("principal components of whole curves need the vertical displacement column");
  const auto tau = moving_average(x, c.shear_stress_kPa, smoothing);
  const auto v = moving_average(x, c.vertical_mm, smoothing);
  std::vector<double> out(2 * points);
  for (std::size_t g = 0; g < points; ++g) {
    const double q = span * static_cast<double>(g + 1) / static_cast<double>(points);
    out[g] = interpolate(x, tau, q);
    out[points + g] = interpolate(x, v, q);
  }
  return out;
}

std::vector<double> moving_average(const std::vector<double>& x, const std::vector<double>& y, double w) {
  std::vector<double> out(y.size());
  std::size_t lo = 0, hi = 0;
  double sum = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    while (hi < x.size() && x[hi] <= x[i] + 0.5 * w) sum += y[hi++];
    while (x[lo] < x[i] - 0.5 * w) sum -= y[lo++];
    out[i] = sum / static_cast<double>(hi - lo);
  }
  return out;
}

std::vector<double> curve_feature_values(const ShearCurve& c, const FeatureSettings& s) {
  const auto& x = c.displacement_mm;
  const std::size_t n = x.size();
  if (n < 3 || c.shear_stress_kPa.size() != n) throw InputError("a shear curve needs at least 3 samples");
  const double span = x.back() - x.front();
  if (span < s.stiffness_window_mm || span < s.residual_window_mm || span < s.dilation_window_mm)
    throw InputError("a shear curve spans " + fmt(span) + " mm, less than the feature windows (stiffness " +
                     fmt(s.stiffness_window_mm) + ", residual " + fmt(s.residual_window_mm) + ", dilation " +
                     fmt(s.dilation_window_mm) + " mm)");
  const auto tau = moving_average(x, c.shear_stress_kPa, s.smoothing_mm);
  std::vector<double> out(curve_feature_names().size(), kNaN);
  out[0] = slope(x, c.shear_stress_kPa, x.front(), x.front() + s.stiffness_window_mm);
  const std::size_t ip = static_cast<std::size_t>(std::max_element(tau.begin(), tau.end()) - tau.begin());
  out[1] = tau[ip];
  out[2] = x[ip];
  out[3] = tau[ip] - tau.back();
  const double ss = slope(x, tau, x[ip], x.back());
  out[4] = std::isfinite(ss) ? ss : 0.0;
  std::vector<double> tail;
  for (std::size_t i = 0; i < n; ++i)
    if (x[i] >= x.back() - s.residual_window_mm) tail.push_back(c.shear_stress_kPa[i]);
  out[5] = mean_of(tail);
  if (c.vertical_mm.size() == n) {
    const auto v = moving_average(x, c.vertical_mm, s.smoothing_mm);
    const std::size_t im = static_cast<std::size_t>(std::min_element(v.begin(), v.end()) - v.begin());
    out[6] = std::max(0.0, v.front() - v[im]);
    out[7] = x[im];
    double rate = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n && x[i] + s.dilation_window_mm <= x.back(); ++i)
      rate = std::max(rate, (interpolate(x, v, x[i] + s.dilation_window_mm) - v[i]) / s.dilation_window_mm);
    out[8] = rate;
    out[9] = v.back() - v[im];
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

std::vector<LabGroup> read_lab_groups(const std::vector<std::string>& files, const std::vector<double>& declared) {
  if (files.empty()) throw InputError("no lab curve files given");
  if (declared.size() != 1 && declared.size() != files.size())
    throw InputError("give one normal stress for all lab curves or one per file (" + std::to_string(files.size()) +
                     " files, " + std::to_string(declared.size()) + " normal stresses)");
  std::vector<LabGroup> groups;
  for (std::size_t k = 0; k < files.size(); ++k) {
    const std::string& f = files[k];
    const double s = declared.size() == 1 ? declared[0] : declared[k];
    if (!(s > 0.0)) throw InputError(f + ": normal stress " + fmt(s) + " kPa must be positive");
    const auto head = header_of(f);
    auto has = [&](const char* c) { return std::find(head.begin(), head.end(), c) != head.end(); };
    for (const char* need : {"shear_displacement_mm", "shear_stress_kPa"})
      if (!has(need)) throw InputError(f + ": missing column '" + need + "' (a lab curve needs shear_displacement_mm, shear_stress_kPa and optionally vertical_displacement_mm, normal_stress_kPa)");
    ShearCurve c = read_shear_curve_csv(f, "shear_displacement_mm", "shear_stress_kPa",
                                        has("vertical_displacement_mm") ? "vertical_displacement_mm" : "");
    for (std::size_t i = 1; i < c.displacement_mm.size(); ++i)
      if (!(c.displacement_mm[i] > c.displacement_mm[i - 1]))
        throw InputError(f + ": shear_displacement_mm does not increase at data row " + std::to_string(i + 1) + " (" +
                         fmt(c.displacement_mm[i - 1], 6) + " then " + fmt(c.displacement_mm[i], 6) + ")");
    if (has("normal_stress_kPa")) {
      const ShearCurve ns = read_shear_curve_csv(f, "shear_displacement_mm", "normal_stress_kPa", "");
      const double m = mean_of(ns.shear_stress_kPa);
      if (std::abs(m - s) > 0.05 * s)
        throw InputError(f + ": normal_stress_kPa averages " + fmt(m) + " kPa, but " + fmt(s) +
                         " kPa is declared for it (more than 5 % apart; replicates must share one normal stress)");
    }
    std::vector<double> tilt;
    for (const auto& h : head) {
      const bool tilt_like = h.rfind("cap_tilt", 0) == 0 || h.rfind("tilt", 0) == 0;
      // cap_tilt_x_rad and cap_tilt_y_rad are the simulation's own columns (a shear.csv read as
      // lab data): not read, not refused.
      if (tilt_like && h != kTiltColumn && h != "cap_tilt_x_rad" && h != "cap_tilt_y_rad")
        throw InputError(f + ": column '" + h + "': a cap tilt is read from the column '" + kTiltColumn +
                         "' only, in radians, positive when the cap's edge toward which the lower box moves goes down "
                         "(docs/diagnosis.md); convert it and rename the column");
    }
    if (has(kTiltColumn)) {
      tilt = read_shear_curve_csv(f, "shear_displacement_mm", kTiltColumn, "").shear_stress_kPa;
      for (std::size_t i = 0; i < tilt.size(); ++i)
        if (std::abs(tilt[i]) > kMaxTiltRad)
          throw InputError(f + ": " + kTiltColumn + " = " + fmt(tilt[i], 6) + " at data row " + std::to_string(i + 1) +
                           " is not a tilt in radians (|tilt| <= " + fmt(kMaxTiltRad) +
                           " rad expected); if it was recorded in mrad divide by 1000, in degrees multiply by pi/180");
    }
    auto g = std::find_if(groups.begin(), groups.end(),
                          [&](const LabGroup& x) { return std::abs(x.normal_stress_kPa - s) <= 1e-9 * s; });
    if (g == groups.end()) {
      groups.push_back({s, {}, {}, {}});
      g = groups.end() - 1;
    }
    if (!g->curves.empty() && g->curves.front().vertical_mm.empty() != c.vertical_mm.empty())
      throw InputError(f + ": has " + (c.vertical_mm.empty() ? "no" : "a") +
                       " vertical_displacement_mm column, unlike its replicate " + g->files.front());
    if (!g->curves.empty() && g->tilt_rad.front().empty() != tilt.empty())
      throw InputError(f + ": has " + (tilt.empty() ? "no" : "a") + " " + kTiltColumn + " column, unlike its replicate " +
                       g->files.front());
    g->files.push_back(f);
    g->curves.push_back(std::move(c));
    g->tilt_rad.push_back(std::move(tilt));
  }
  return groups;
}

std::string Target::key() const {
  return normal_stress_kPa > 0.0 ? feature + " @ " + fmt(normal_stress_kPa, 4) + " kPa" : feature;
}

std::vector<Target> targets_from_curves(const std::vector<LabGroup>& groups, const FeatureSettings& fs,
                                        const MeasurementNoise& noise) {
  std::vector<Target> out;
  const auto& names = curve_feature_names();
  for (const LabGroup& g : groups) {
    std::vector<std::vector<double>> values;
    const bool tilt = !g.tilt_rad.empty() && !g.tilt_rad.front().empty();
    std::vector<std::string> all = names;
    if (tilt) all.insert(all.end(), tilt_feature_names().begin(), tilt_feature_names().end());
    for (std::size_t k = 0; k < g.curves.size(); ++k) {
      try {
        values.push_back(curve_feature_values(g.curves[k], fs));
        if (tilt) {
          const auto t = tilt_feature_values(g.curves[k], g.tilt_rad[k], fs);
          values.back().insert(values.back().end(), t.begin(), t.end());
        }
      } catch (const InputError& e) {
        throw InputError(g.files[k] + ": " + e.what());
      }
    }
    for (std::size_t f = 0; f < all.size(); ++f) {
      std::vector<double> v;
      for (const auto& r : values)
        if (std::isfinite(r[f])) v.push_back(r[f]);
      if (v.size() != values.size()) continue;  // the lab lacks this feature
      Target t;
      t.normal_stress_kPa = g.normal_stress_kPa;
      t.feature = all[f];
      t.mean = mean_of(v);
      t.n = v.size();
      const double floor = noise_floor(all[f], noise, fs);
      if (v.size() >= noise.min_replicates) {
        const double sd = sample_sd(v);
        t.sd = std::max(sd, floor);
        t.scatter_source = sd >= floor ? "replicates" : "instrument floor";
      } else {
        t.sd = floor;
        t.scatter_source = "stated noise";
      }
      out.push_back(t);
    }
  }
  return out;
}

FeatureMap feature_map(const std::vector<std::pair<double, std::vector<double>>>& per_stress) {
  FeatureMap m;
  const auto& names = curve_feature_names();
  std::vector<double> sig, peak;
  std::vector<std::string> all = names;  // curve features, then tilt features where given
  all.insert(all.end(), tilt_feature_names().begin(), tilt_feature_names().end());
  for (const auto& [s, v] : per_stress) {
    for (std::size_t f = 0; f < all.size() && f < v.size(); ++f) {
      Target t;
      t.normal_stress_kPa = s;
      t.feature = all[f];
      m[t.key()] = v[f];
    }
    if (v.size() > 1 && std::isfinite(v[1])) sig.push_back(s), peak.push_back(v[1]);
  }
  if (sig.size() >= 2) m["phi_peak"] = fit_mohr_coulomb(sig, peak, true).phi_deg;
  return m;
}

GapReport gaps(const std::vector<Target>& targets, const FeatureMap& sim) {
  GapReport r;
  double sum = 0;
  for (const Target& t : targets) {
    const auto it = sim.find(t.key());
    double z = kNaN;
    if (it != sim.end() && std::isfinite(it->second) && t.sd > 0) z = (it->second - t.mean) / t.sd;
    r.z.push_back(z);
    if (std::isfinite(z)) {
      sum += z * z;
      r.chi2 += z * z / (1.0 + (t.n > 0 ? 1.0 / static_cast<double>(t.n) : 0.0));
      ++r.used;
    }
  }
  r.overall = r.used ? std::sqrt(sum / static_cast<double>(r.used)) : kNaN;
  return r;
}

std::vector<BandExit> band_exits(const LabGroup& lab, const ShearCurve& sim, const MeasurementNoise& noise,
                                 double k, double smoothing_mm) {
  std::vector<BandExit> out;
  if (lab.curves.empty() || sim.displacement_mm.size() < 2) return out;
  double lo = sim.displacement_mm.front(), hi = sim.displacement_mm.back();
  for (const auto& c : lab.curves) lo = std::max(lo, c.displacement_mm.front()), hi = std::min(hi, c.displacement_mm.back());
  const std::size_t m = 200;
  const bool vertical = !lab.curves.front().vertical_mm.empty() && sim.vertical_mm.size() == sim.displacement_mm.size();
  for (int q = 0; q < (vertical ? 2 : 1); ++q) {
    auto series = [&](const ShearCurve& c) {
      return moving_average(c.displacement_mm, q == 0 ? c.shear_stress_kPa : c.vertical_mm, smoothing_mm);
    };
    std::vector<std::vector<double>> labs;
    for (const auto& c : lab.curves) labs.push_back(series(c));
    const auto s = series(sim);
    const double floor = q == 0 ? noise.stress_kPa : noise.vertical_mm;
    bool in = false;
    BandExit cur{q == 0 ? "shear stress" : "vertical displacement", 0, 0, 0};
    for (std::size_t i = 0; i <= m; ++i) {
      const double x = lo + (hi - lo) * static_cast<double>(i) / m;
      std::vector<double> v;
      for (std::size_t r = 0; r < labs.size(); ++r) v.push_back(interpolate(lab.curves[r].displacement_mm, labs[r], x));
      const double sd = v.size() >= noise.min_replicates ? std::max(sample_sd(v), floor) : floor;
      const double z = std::abs(interpolate(sim.displacement_mm, s, x) - mean_of(v)) / sd;
      if (z > k) {
        if (!in) cur.from_mm = x, cur.worst_z = 0, in = true;
        cur.to_mm = x;
        cur.worst_z = std::max(cur.worst_z, z);
      } else if (in) {
        out.push_back(cur);
        in = false;
      }
    }
    if (in) out.push_back(cur);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

double Effect::control_to_unit(double m) const {
  return log_scale ? std::log(m / prior_low) / std::log(prior_high / prior_low)
                   : (m - prior_low) / (prior_high - prior_low);
}

double Effect::control_from_unit(double u) const {
  return log_scale ? prior_low * std::pow(prior_high / prior_low, u) : prior_low + u * (prior_high - prior_low);
}

namespace {
// Piecewise-linear interpolation of y(x) through knots with x strictly increasing, linear beyond
// the end segments (interpolate above holds the end values instead).
double through_knots(const std::vector<double>& x, const std::vector<double>& y, double v) {
  std::size_t i = 1;
  while (i + 1 < x.size() && v > x[i]) ++i;
  const double w = (v - x[i - 1]) / (x[i] - x[i - 1]);
  return y[i - 1] + w * (y[i] - y[i - 1]);
}
}  // namespace

double Effect::to_unit(double m) const {
  const double c = control_to_unit(m);
  return map_unit.empty() ? c : through_knots(map_control, map_unit, c);
}

double Effect::from_unit(double u) const {
  if (map_unit.empty()) return control_from_unit(u);
  if (map_unit.front() < map_unit.back()) return control_from_unit(through_knots(map_unit, map_control, u));
  const std::vector<double> x(map_unit.rbegin(), map_unit.rend()), y(map_control.rbegin(), map_control.rend());
  return control_from_unit(through_knots(x, y, u));
}

double Effect::void_ratio_shift(double u) const {
  if (!on_void_ratio_scale()) return std::numeric_limits<double>::quiet_NaN();
  return void_ratio_prior->first + u * (void_ratio_prior->second - void_ratio_prior->first);
}

namespace {
std::string signed_fmt(double v, int digits) { return (v > 0 ? "+" : "") + fmt(v, digits); }
}  // namespace

std::string Effect::format(double m) const {
  std::string s = fmt(m, 3) + (unit.empty() ? "" : " " + unit);
  if (on_void_ratio_scale()) s += " (Delta e " + signed_fmt(void_ratio_shift(to_unit(m)), 2) + ")";
  return s;
}

std::string Effect::prior_text() const {
  const std::string control = fmt(prior_low, 3) + " - " + fmt(prior_high, 3) + (unit.empty() ? "" : " " + unit);
  if (!void_ratio_prior) return control;
  return "Delta e " + signed_fmt(void_ratio_prior->first, 3) + " to " + signed_fmt(void_ratio_prior->second, 3) +
         " (through " + parameter + ", designed over " + control + ")";
}

void set_void_ratio_map(Effect& e, const std::vector<double>& u, const std::vector<double>& shift) {
  const std::string w = "effect " + e.name + ": ";
  if (!e.void_ratio_prior) throw InputError(w + "has no 'prior void ratio'");
  if (u.size() < 2 || u.size() != shift.size())
    throw InputError(w + "the void-ratio prior needs the void ratio reached at 2 or more design magnitudes, got " +
                     std::to_string(std::min(u.size(), shift.size())));
  std::string reached;
  for (std::size_t j = 0; j < shift.size(); ++j) reached += (j ? ", " : "") + signed_fmt(shift[j], 3);
  const bool up = shift.back() > shift.front();
  for (std::size_t j = 1; j < shift.size(); ++j)
    if (!(u[j] > u[j - 1]) || (up ? !(shift[j] > shift[j - 1]) : !(shift[j] < shift[j - 1])))
      throw InputError(w + "the void ratio reached is not strictly monotone in " + e.parameter + " over the design (" +
                       reached + " at its " + std::to_string(shift.size()) +
                       " magnitudes): a prior on Delta e needs a control that moves e one way");
  const auto [lo, hi] = *e.void_ratio_prior;
  const double smin = std::min(shift.front(), shift.back()), smax = std::max(shift.front(), shift.back());
  if (lo < smin || hi > smax)
    throw InputError(w + "prior void ratio " + signed_fmt(lo, 3) + ", " + signed_fmt(hi, 3) +
                     " lies outside the shifts its design reached, " + signed_fmt(smin, 3) + " to " + signed_fmt(smax, 3) +
                     " (" + reached + "): narrow it, or widen the 'prior' of " + e.parameter);
  e.map_control = u;
  e.map_unit.resize(shift.size());
  for (std::size_t j = 0; j < shift.size(); ++j) e.map_unit[j] = (shift[j] - lo) / (hi - lo);
}

std::vector<Effect> read_effect_library(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the effect library");
  std::vector<Effect> out;
  std::string line;
  std::size_t no = 0, start = 0;
  bool open = false, has_prior = false;
  Effect e;
  auto where = [&](std::size_t l) { return path + ": line " + std::to_string(l) + ": "; };
  auto number = [&](std::string_view s, const std::string& key) {
    double v;
    const auto t = csv::trim(s);
    if (t == "inf") return std::numeric_limits<double>::infinity();
    if (t == "-inf") return -std::numeric_limits<double>::infinity();
    if (!csv::parse_double(t, v)) throw InputError(where(no) + key + ": '" + std::string(t) + "' is not a number");
    return v;
  };
  auto pair = [&](const std::string& v, const std::string& key) {
    const auto f = csv::split_fields(v);
    if (f.size() != 2) throw InputError(where(no) + key + " needs two numbers 'low, high', got '" + v + "'");
    return std::make_pair(number(f[0], key), number(f[1], key));
  };
  auto finish = [&]() {
    const std::string w = where(start) + "effect " + e.name + ": ";
    if (e.parameter.empty()) throw InputError(w + "no 'parameter'");
    if (!has_prior) throw InputError(w + "no 'prior'");
    if (!(e.prior_low < e.prior_high))
      throw InputError(w + "prior " + fmt(e.prior_low) + ", " + fmt(e.prior_high) + " must have low < high");
    if (e.prior_low < e.bound_low || e.prior_high > e.bound_high)
      throw InputError(w + "prior " + fmt(e.prior_low) + ", " + fmt(e.prior_high) +
                       " lies outside the physical bounds " + fmt(e.bound_low) + ", " + fmt(e.bound_high) + " of " +
                       e.parameter);
    if (e.log_scale && !(e.prior_low > 0.0))
      throw InputError(w + "a log-scale prior needs a positive low end, got " + fmt(e.prior_low));
    if (e.baseline_value && (*e.baseline_value < e.prior_low || *e.baseline_value > e.prior_high))
      throw InputError(w + "baseline " + fmt(*e.baseline_value) + " lies outside the prior");
    if (e.void_ratio_prior) {
      const auto [lo, hi] = *e.void_ratio_prior;
      if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi))
        throw InputError(w + "prior void ratio " + fmt(lo) + ", " + fmt(hi) + " must be finite with low < high");
      if (!e.preparation)
        throw InputError(w + "'prior void ratio' needs 'stage = preparation' (a shear-stage effect shears the "
                             "baseline's specimens and does not move their void ratio)");
    }
    for (const auto& x : out)
      if (x.name == e.name) throw InputError(w + "defined twice");
    out.push_back(e);
  };
  while (std::getline(in, line)) {
    ++no;
    const auto hash = line.find('#');
    const std::string body(csv::trim(std::string_view(line).substr(0, hash)));
    if (body.empty()) continue;
    if (!open) {
      if (body.rfind("effect ", 0) != 0) throw InputError(where(no) + "expected 'effect NAME', found '" + body + "'");
      e = Effect{};
      has_prior = false;
      e.name = std::string(csv::trim(std::string_view(body).substr(7)));
      if (e.name.empty() || e.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos)
        throw InputError(where(no) + "effect name '" + e.name + "' must be lower-case letters, digits and _");
      open = true;
      start = no;
      continue;
    }
    if (body == "end") {
      finish();
      open = false;
      continue;
    }
    const auto eq = body.find('=');
    if (eq == std::string::npos) throw InputError(where(no) + "expected 'key = value' or 'end', found '" + body + "'");
    const std::string key(csv::trim(std::string_view(body).substr(0, eq)));
    const std::string value(csv::trim(std::string_view(body).substr(eq + 1)));
    if (key.rfind("set ", 0) == 0) {
      const std::string p(csv::trim(std::string_view(key).substr(4)));
      if (p.find('/') == std::string::npos) throw InputError(where(no) + "'" + key + "': give Subsection/entry");
      e.settings.emplace_back(p, value);
    } else if (key == "description") {
      e.description = value;
    } else if (key == "parameter") {
      if (value.find('/') == std::string::npos) throw InputError(where(no) + "parameter '" + value + "': give Subsection/entry");
      e.parameter = value;
    } else if (key == "unit") {
      e.unit = value;
    } else if (key == "prior") {
      std::tie(e.prior_low, e.prior_high) = pair(value, key);
      has_prior = true;
    } else if (key == "bounds") {
      std::tie(e.bound_low, e.bound_high) = pair(value, key);
    } else if (key == "scale") {
      if (value != "linear" && value != "log") throw InputError(where(no) + "scale '" + value + "': allowed linear, log");
      e.log_scale = value == "log";
    } else if (key == "stage") {
      if (value != "shear" && value != "preparation")
        throw InputError(where(no) + "stage '" + value + "': allowed shear, preparation");
      e.preparation = value == "preparation";
    } else if (key == "baseline") {
      e.baseline_value = number(value, key);
    } else if (key == "prior void ratio") {
      e.void_ratio_prior = pair(value, key);
    } else {
      throw InputError(where(no) + "unknown key '" + key +
                       "' (allowed: description, parameter, unit, prior, prior void ratio, bounds, scale, stage, "
                       "baseline, set ...)");
    }
  }
  if (open) throw InputError(where(start) + "effect " + e.name + " has no 'end'");
  if (out.empty()) throw InputError(path + ": no effects defined");
  return out;
}

std::vector<Effect> select_effects(const std::vector<Effect>& lib, const std::vector<std::string>& names,
                                   const std::string& where) {
  if (names.empty()) return lib;
  std::vector<Effect> out;
  for (const auto& n : names) {
    const auto it = std::find_if(lib.begin(), lib.end(), [&](const Effect& e) { return e.name == n; });
    if (it == lib.end()) {
      std::string known;
      for (const auto& e : lib) known += (known.empty() ? "" : ", ") + e.name;
      throw InputError(where + ": unknown effect '" + n + "'. known: " + known);
    }
    out.push_back(*it);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

std::optional<Calibration> calibrate(const EffectScan& scan, const std::vector<Target>& targets,
                                     const GapReport& before) {
  std::vector<std::pair<double, const FeatureMap*>> pts;
  for (std::size_t j = 0; j < scan.magnitudes.size(); ++j)
    if (!scan.features[j].empty()) pts.emplace_back(scan.effect->to_unit(scan.magnitudes[j]), &scan.features[j]);
  if (pts.size() < 2) return std::nullopt;
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  auto at = [&](double u) {
    FeatureMap m;
    for (const Target& t : targets) {
      const std::string k = t.key();
      std::vector<double> xs, ys;
      for (const auto& [x, f] : pts) {
        const auto it = f->find(k);
        if (it != f->end() && std::isfinite(it->second)) xs.push_back(x), ys.push_back(it->second);
      }
      if (!xs.empty()) m[k] = interpolate(xs, ys, u);
    }
    return m;
  };
  const int n = 400;
  std::vector<double> chi(n + 1);
  std::size_t best = 0;
  for (int i = 0; i <= n; ++i) {
    chi[i] = gaps(targets, at(static_cast<double>(i) / n)).chi2;
    if (chi[i] < chi[best]) best = i;
  }
  std::size_t lo = best, hi = best;
  while (lo > 0 && chi[lo - 1] <= chi[best] + 1.0) --lo;
  while (hi < static_cast<std::size_t>(n) && chi[hi + 1] <= chi[best] + 1.0) ++hi;
  Calibration c;
  c.effect = scan.effect->name;
  c.magnitude = scan.effect->from_unit(static_cast<double>(best) / n);
  c.low = scan.effect->from_unit(static_cast<double>(lo) / n);
  c.high = scan.effect->from_unit(static_cast<double>(hi) / n);
  c.at_prior_edge = best == 0 || best == static_cast<std::size_t>(n);
  c.predicted = at(static_cast<double>(best) / n);
  c.after = gaps(targets, c.predicted);
  c.closed_fraction = before.overall > 0 ? 1.0 - c.after.overall / before.overall : 0.0;
  double spread = 0;
  for (std::size_t t = 0; t < targets.size(); ++t) {
    double zmin = 1e300, zmax = -1e300;
    for (const auto& [x, f] : pts) {
      const double z = gaps({targets[t]}, *f).z[0];
      if (std::isfinite(z)) zmin = std::min(zmin, z), zmax = std::max(zmax, z);
    }
    if (zmax >= zmin) spread = std::max(spread, zmax - zmin);
  }
  c.flat = spread < 0.5;
  return c;
}

Diagnosis rank_effects(const std::vector<Target>& targets, const FeatureMap& baseline,
                       std::vector<Calibration> cals, const std::vector<EffectScan>& scans) {
  Diagnosis d;
  d.targets = targets;
  d.baseline = baseline;
  d.before = gaps(targets, baseline);
  // Penalty per calibrated parameter: the chi2_1 threshold that a fit to pure scatter exceeds
  // with probability 5 % / (number of effects tried) (Bonferroni), so that trying many effects
  // does not by itself attribute the gap to one of them.
  const double penalty = chi2_1_quantile(0.05 / std::max<std::size_t>(1, cals.size()));
  double amin = d.before.chi2;
  for (const auto& c : cals) amin = std::min(amin, c.after.chi2 + penalty);
  double sum = std::exp(-0.5 * (d.before.chi2 - amin));
  for (auto& c : cals) sum += (c.weight = std::exp(-0.5 * (c.after.chi2 + penalty - amin)));
  d.none_weight = std::exp(-0.5 * (d.before.chi2 - amin)) / sum;
  for (auto& c : cals) c.weight /= sum;
  std::sort(cals.begin(), cals.end(), [](const Calibration& a, const Calibration& b) { return a.weight > b.weight; });
  d.ranking = std::move(cals);
  const Calibration* top = d.ranking.empty() ? nullptr : &d.ranking.front();
  std::ostringstream v;
  if (!top || d.none_weight >= top->weight) {
    d.best = "none";
    if (d.before.overall <= 2.0)
      v << "No effect needed: the baseline lies within the lab scatter (overall gap " << fmt(d.before.overall)
        << " sd; relative likelihood of no effect " << fmt(d.none_weight, 2) << ").";
    else if (top)
      v << "No single effect explains it: the overall gap is " << fmt(d.before.overall)
        << " sd, and the best candidate, " << top->effect << ", brings it only to " << fmt(top->after.overall)
        << " sd, too little to justify a calibrated parameter (relative likelihood " << fmt(top->weight, 2) << ").";
    else
      v << "No effect was calibrated; the overall gap is " << fmt(d.before.overall) << " sd.";
  } else {
    d.best = top->effect;
    const Calibration* second = d.ranking.size() > 1 ? &d.ranking[1] : nullptr;
    const Effect* eff = nullptr;
    for (const auto& s : scans)
      if (s.effect->name == top->effect) eff = s.effect;
    const std::string mag = eff ? eff->format(top->magnitude) : fmt(top->magnitude);
    if (top->closed_fraction < 0.5 && top->after.overall > 2.0)
      v << "No single effect explains it: the best, " << top->effect << " at " << mag << ", closes only "
        << fmt(100 * top->closed_fraction, 2) << " % of the gap (" << fmt(d.before.overall) << " -> "
        << fmt(top->after.overall) << " sd).";
    else
      v << top->effect << " explains the gap best: at " << mag << " (interval "
        << (eff ? eff->format(top->low) : fmt(top->low)) << " to " << (eff ? eff->format(top->high) : fmt(top->high))
        << (top->at_prior_edge ? ", at the edge of its prior" : "") << ") the overall gap shrinks from "
        << fmt(d.before.overall) << " to " << fmt(top->after.overall) << " sd (relative likelihood "
        << fmt(top->weight, 2) << ").";
    if (second && second->weight > top->weight / 3.0)
      v << " Not identifiable: " << top->effect << " and " << second->effect
        << " are confounded (relative likelihoods " << fmt(top->weight, 2) << " and " << fmt(second->weight, 2)
        << "; " << second->effect << " brings the gap to " << fmt(second->after.overall) << " sd).";
    for (std::size_t t = 0; t < targets.size(); ++t) {
      const double z0 = d.before.z[t], z1 = top->after.z[t];
      if (!std::isfinite(z0) || !std::isfinite(z1)) continue;
      std::ostringstream s;
      if (std::abs(z0) >= 2.0 && std::abs(z1) < std::abs(z0) - 1.0)
        s << "the " << targets[t].key() << " gap (" << fmt(z0, 2) << " sd) closes to " << fmt(z1, 2) << " sd with "
          << top->effect;
      else if (std::abs(z0) >= 2.0 && std::abs(z1 - z0) < 0.5)
        s << targets[t].key() << " is unaffected (" << fmt(z0, 2) << " sd before and " << fmt(z1, 2) << " after)";
      else if (std::abs(z1) > std::abs(z0) + 1.0)
        s << targets[t].key() << " moves away, from " << fmt(z0, 2) << " to " << fmt(z1, 2) << " sd";
      if (!s.str().empty()) d.explanation.push_back(s.str());
    }
  }
  d.verdict = v.str();
  return d;
}

}  // namespace analysis
