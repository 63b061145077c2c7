#pragma once
// Direct shear curves: reading a run's CSV and extracting the features compared with the
// laboratory tests (peak, residual, initial stiffness, contraction, dilation rate at peak).
#include <istream>
#include <string>
#include <vector>

#include "dem/errors.h"  // the project's one error hierarchy (self-contained)

namespace analysis {

// Raised on bad input to the analysis library; the message is one line naming the file (and
// the line) or the argument, and what was wrong. The same type as dem::InputError, so that
// every executable maps it to the same exit status.
using InputError = dem::InputError;

// One shear curve, all vectors of equal length, displacement non-decreasing.
// vertical_mm: vertical displacement of the top cap, positive = upward (dilation), negative =
// downward (contraction). Empty when the curve was read without a vertical column.
struct ShearCurve {
  std::vector<double> displacement_mm, shear_stress_kPa, vertical_mm;
};

// Reads a comma-separated file with a header line of column names. Blank lines and lines
// starting with '#' are skipped; fields may carry surrounding blanks; extra columns are
// ignored. v_col may be empty to read no vertical column. Throws InputError (naming the file
// and, where there is one, the line) if the file cannot be opened, has no header, lacks a
// named column, has a row with too few fields, a value that is not a finite number, a
// displacement smaller than the one before it, or no data rows.
ShearCurve read_shear_curve_csv(const std::string& path,
                                const std::string& x_col = "shear_displacement_mm",
                                const std::string& y_col = "shear_stress_kPa",
                                const std::string& v_col = "vertical_displacement_mm");
// The same from a stream; `path` names it in messages.
ShearCurve read_shear_curve_csv(std::istream& in, const std::string& path,
                                const std::string& x_col = "shear_displacement_mm",
                                const std::string& y_col = "shear_stress_kPa",
                                const std::string& v_col = "vertical_displacement_mm");

// Half-width of the window for the dilation rate at peak (mm).
constexpr double kDilationHalfWindowMm = 0.25;

struct CurveFeatures {
  double peak_kPa;                      // largest raw (unsmoothed) sample of the shear stress
  double displacement_at_peak_mm;       // displacement of the first sample reaching the peak
  double residual_kPa;                  // mean stress over the last residual_window_mm
  double residual_window_mm;            // the window used for residual_kPa
  double initial_stiffness_kPa_per_mm;  // least-squares slope over the first stiffness window
  double max_contraction_mm;  // minimum of vertical_mm (negative = contraction); NaN if none
  double displacement_at_max_contraction_mm;  // displacement of that minimum; NaN if none
  double dilation_rate_at_peak;  // d(vertical)/d(shear) at the peak (dimensionless); NaN if none
};

// Features of a curve:
// - peak: the raw maximum of the samples (no smoothing, so noise raises it; smooth beforehand if
//   wanted);
// - residual: the displacement-weighted mean (trapezoidal rule, window start interpolated
//   linearly) of the stress over [x_last - residual_window_mm, x_last];
// - initial stiffness: least-squares slope of stress on displacement over the samples in
//   [x_first, x_first + stiffness_window_mm] (x_first is normally 0);
// - max contraction: the minimum of vertical_mm and where it occurs;
// - dilation rate: least-squares slope of vertical_mm on displacement over the samples within
//   kDilationHalfWindowMm of the peak (widened to the neighbouring samples if fewer than two
//   distinct displacements fall inside).
// Vertical features are NaN when the curve has no vertical column. Throws InputError for an
// empty curve, vectors of unequal length, non-positive or non-finite windows, a window longer
// than the curve's displacement span, or fewer than two distinct displacements in the stiffness
// window.
CurveFeatures curve_features(const ShearCurve& curve, double residual_window_mm = 1.0,
                             double stiffness_window_mm = 0.2);

}  // namespace analysis
