#pragma once
// Particle characterisation (Kittu, Chapter 5 and Appendix A): shape descriptors from
// measured diameters, and the Hertz / Greenwood-Tripp analysis of the uniaxial compression of
// one sphere between two platens (Young's modulus, plastic offset, hardness).
//
// Units are the laboratory's: lengths in mm, forces in N, moduli and hardness in MPa
// (N/mm2), so that N = 4/3 R^0.5 E* delta^1.5 holds without conversion factors.
#include <cstddef>
#include <string>
#include <vector>

#include "analysis/shear_curve.h"  // InputError

namespace analysis {

// ------------------------------------------------------------------------------------------
// Shape descriptors

// d_min / d_max of the measured diameters (the dissertation's Tables A.5-A.11 and 5.1 print
// this ratio; its Eq. 2.7 writes the inverse). Throws InputError unless all are > 0.
double aspect_ratio(const std::vector<double>& diameters_mm);

// True sphericity of Eq. 2.8 (Cavarretta 2009) from three orthogonal diameters.
double true_sphericity(double d1_mm, double d2_mm, double d3_mm);

// Area of the elliptical cross-section with the two diameters a and b (mm2).
double ellipse_area(double a_mm, double b_mm);
// Perimeter of that ellipse (Ramanujan's second approximation) (mm).
double ellipse_perimeter(double a_mm, double b_mm);

// 2D circularity C = 4 pi A / P^2 (1 for a circle). Eq. 2.9 is printed as 4 pi A / P, which
// has the dimension of a length; the square on P is restored here.
double circularity(double area_mm2, double perimeter_mm);

// The Appendix A columns of one particle measured along three orthogonal axes.
struct ShapeDescriptors {
  double aspect_ratio;     // d_min / d_max of d1, d2, d3
  double sphericity;       // Eq. 2.8
  double area_mm2[3];      // cross-sections on the principal planes 1;2, 1;3, 2;3
  double perimeter_mm[3];  // their perimeters
  double circularity[3];   // C_12, C_13, C_23
  double circularity_mean;
};
ShapeDescriptors shape_descriptors(double d1_mm, double d2_mm, double d3_mm);

// One particle of a diameter table (data/characterization/shape_tables.csv).
struct ShapeMeasurement {
  std::string table;     // e.g. "A.5"
  std::string material;  // "gypsum" or "photopolymer"
  double nominal_mm;     // nominal (printed model) diameter
  int specimen;          // row within the table, from 1
  double d_mm[3];        // d1, d2, d3
};
// Reads the columns table, material, nominal_diameter_mm, specimen, d1_mm, d2_mm, d3_mm
// (others ignored). Throws InputError naming the file and line for a missing column, a
// short row, a non-numeric or non-positive diameter, or an empty table.
std::vector<ShapeMeasurement> read_shape_table(const std::string& path);

// ------------------------------------------------------------------------------------------
// Hertzian contact of a sphere on a flat platen

// 1/E* = (1 - nu^2)/E + (1 - nu_p^2)/E_p (Eq. 2.11 with the squares on nu that it is printed
// without; the printed E* of Figs. 5.15-5.18 follow from the squared form).
double effective_modulus(double e_MPa, double nu, double e_platen_MPa, double nu_platen);
// Inverse: the particle's E from E* and the platen. Throws InputError when E* is not below
// the platen's own E_p / (1 - nu_p^2) (no positive particle modulus would give it).
double youngs_modulus_from_effective(double e_star_MPa, double nu, double e_platen_MPa,
                                     double nu_platen);
// Hertzian constant K = 4/3 R^0.5 E* of N = K delta^1.5 (Eq. 2.10) in MPa mm^0.5 = N mm^-1.5
// (the dissertation labels it "MPa(mm^-0.5)").
double hertz_constant(double radius_mm, double e_star_MPa);
// Greenwood-Tripp threshold N_GT = 100 RMS_f E* (2 R RMS_f)^0.5 (Eq. 2.12) (N).
double greenwood_tripp_threshold(double rms_f_mm, double e_star_MPa, double radius_mm);
// Plastic displacement delta_pm = R (3 pi H / (4 E*))^2 (Eq. 2.13, with E* as reproduces the
// "plastic displacement predicted" of Figs. 5.15-5.18) (mm).
double plastic_displacement(double radius_mm, double hardness_MPa, double e_star_MPa);
// Eq. 2.13 solved for H = 4 E* / (3 pi) (delta_pm / R)^0.5 (MPa).
double hardness_from_plastic_displacement(double radius_mm, double delta_pm_mm, double e_star_MPa);

// ------------------------------------------------------------------------------------------
// Load-displacement curves and the Hertz fit

// One compression curve: platen approach (mm, non-decreasing) and load (N).
struct LoadCurve {
  std::vector<double> displacement_mm, load_N;
};

// Reads a CSV with a header naming the columns displacement_mm and load_N (others ignored;
// blank lines and '#' comments skipped). Throws InputError naming the file and the line for a
// file that cannot be opened, a missing column, a short row, a non-numeric value, a
// displacement smaller than the one before it, or no data rows.
LoadCurve read_load_curve_csv(const std::string& path);

// The test: one sphere between two platens of the same material.
struct CompressionSetup {
  double diameter_mm = 0.0;
  double rms_f_mm = 0.0;                 // flattened roughness RMS_f (Table 5.2)
  double poisson_ratio = 0.27;           // of the particle (Ch. 5, gypsum)
  double platen_modulus_MPa = 200000.0;  // steel platen (Ch. 5)
  double platen_poisson_ratio = 0.27;    // as the dissertation assumed for the platen
  // Contacts in series whose overlaps add up to the measured displacement: 2 for a sphere
  // between two platens (each contact takes half of the approach), 1 when the displacement is
  // that of one contact.
  int contacts = 2;

  double radius_mm() const { return 0.5 * diameter_mm; }  // R = d / 2 (sphere on a flat)
  // Throws InputError naming the setting when a value is out of range.
  void validate() const;
};

struct HertzFit {
  double youngs_modulus_MPa;  // particle E
  double e_star_MPa;          // E*
  double hertz_constant;      // K = 4/3 R^0.5 E* (MPa mm^0.5)
  double radius_mm;           // R
  double n_gt_N;              // Greenwood-Tripp threshold with the fitted E*
  double plastic_offset_mm;   // delta_p: intercept of the fitted curve on the displacement axis
  double delta_pm_mm;         // per-contact plastic displacement delta_p / contacts
  double hardness_MPa;        // H from delta_pm (Eq. 2.13)
  double h_over_e_squared;    // (H / E)^2
  double n_max_N;             // largest load of the curve (crushing load if it broke)
  std::size_t n_used;         // samples fitted: N > N_GT, up to the largest load
  double rms_residual_N;      // root mean square of N - N_fit over the fitted samples
  double r_squared;           // 1 - SS_res / SS_tot over the fitted samples
  int iterations;             // threshold updates until the fitted set stopped changing
};

// Load of the fitted curve at a platen approach (N): K (d - delta_p)^1.5 / contacts^1.5 for
// d > delta_p, else 0.
double hertz_load(const HertzFit& fit, int contacts, double displacement_mm);

// Fits N = K ((delta - delta_p) / contacts)^1.5 by least squares to the samples with
// N > N_GT up to the largest load, K = 4/3 R^0.5 E*; N_GT (Eq. 2.12) depends on the fitted
// E*, so the fit is repeated until the set of samples above it stops changing. Start: a
// straight-line fit of N^(2/3) on delta; then Gauss-Newton on N itself. Throws InputError
// for an invalid setup, curves of unequal length, fewer than 3 samples above the threshold,
// or a fit with no positive modulus.
HertzFit fit_hertz(const LoadCurve& curve, const CompressionSetup& setup);

// Mean, sample standard deviation (n - 1) and coefficient of variation (sd / mean), as in
// Table 5.4. Throws InputError for fewer than two values.
struct Statistics {
  double mean, standard_deviation, coefficient_of_variation;
};
Statistics sample_statistics(const std::vector<double>& values);

}  // namespace analysis
