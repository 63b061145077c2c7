#pragma once
// Mohr-Coulomb failure envelope from peak shear stresses at several normal stresses.
#include <cstddef>
#include <vector>

#include "analysis/shear_curve.h"  // InputError

namespace analysis {

struct MohrCoulombFit {
  double phi_deg;       // angle of shearing resistance, atan(slope)
  double cohesion_kPa;  // intercept c (0 when fitted through the origin)
  double r_squared;     // 1 - SS_res / SS_tot, SS_tot about the mean shear stress
  std::size_t n;        // number of points fitted
};

// Least-squares fit of tau = c + sigma tan(phi) (or tau = sigma tan(phi) when through_origin).
// r_squared uses the centred total sum of squares in both cases, so it can be negative for a
// poor fit through the origin; it is 1 when every residual is zero and NaN when the shear
// stresses are all equal but not fitted exactly. Throws InputError if the vectors differ in
// length, hold a non-finite value, or give fewer than 2 distinct normal stresses (fewer than 1
// non-zero normal stress through the origin).
MohrCoulombFit fit_mohr_coulomb(const std::vector<double>& normal_kPa,
                                const std::vector<double>& shear_kPa, bool through_origin = false);

// Secant angle of shearing resistance atan(tau / sigma) in degrees. Throws InputError unless
// sigma > 0 and both are finite.
double secant_phi_deg(double sigma, double tau);

}  // namespace analysis
