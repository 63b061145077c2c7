#include "analysis/mohr_coulomb.h"
#include "dem/constants.h"

#include "analysis/csv_fields.h"
#include "io/number_format.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace analysis {

namespace {

using dem::kPi;

std::string fmt(double v) { return dem::format_number(v, 10); }

double rad_to_deg(double rad) {
  return rad * 180.0 / kPi;
}

}  // namespace

MohrCoulombFit fit_mohr_coulomb(const std::vector<double>& normal_kPa,
                                const std::vector<double>& shear_kPa, bool through_origin) {
  const std::size_t n = normal_kPa.size();
  if (shear_kPa.size() != n)
    throw InputError("fit_mohr_coulomb: " + std::to_string(n) + " normal stresses but " +
                     std::to_string(shear_kPa.size()) + " shear stresses");
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(normal_kPa[i]) || !std::isfinite(shear_kPa[i]))
      throw InputError("fit_mohr_coulomb: point " + std::to_string(i) + " is not finite");

  std::size_t distinct = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (through_origin && normal_kPa[i] == 0.0) continue;
    bool seen = false;
    for (std::size_t j = 0; j < i && !seen; ++j) seen = normal_kPa[j] == normal_kPa[i];
    if (!seen) ++distinct;
  }
  const std::size_t required = through_origin ? 1 : 2;
  if (distinct < required)
    throw InputError("fit_mohr_coulomb: " + std::to_string(distinct) +
                     " distinct normal stress(es), at least " + std::to_string(required) +
                     (through_origin ? " non-zero one needed for a fit through the origin"
                                     : " needed to fit cohesion and friction angle"));

  // Linear least squares A p = tau with rows [1, sigma] (or [sigma]), solved by a rank-revealing
  // QR decomposition.
  const Eigen::Index cols = through_origin ? 1 : 2;
  Eigen::MatrixXd a(static_cast<Eigen::Index>(n), cols);
  Eigen::VectorXd b(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    if (through_origin) {
      a(r, 0) = normal_kPa[i];
    } else {
      a(r, 0) = 1.0;
      a(r, 1) = normal_kPa[i];
    }
    b(r) = shear_kPa[i];
  }
  const Eigen::VectorXd p = a.colPivHouseholderQr().solve(b);
  const double cohesion = through_origin ? 0.0 : p(0);
  const double slope = through_origin ? p(0) : p(1);

  // Coefficient of determination (standard definition): R^2 = 1 - SS_res / SS_tot.
  const double mean = b.mean();
  const double ss_res = (a * p - b).squaredNorm();
  const double ss_tot = (b.array() - mean).square().sum();
  double r2;
  if (ss_res == 0.0)
    r2 = 1.0;
  else if (ss_tot == 0.0)
    r2 = std::numeric_limits<double>::quiet_NaN();
  else
    r2 = 1.0 - ss_res / ss_tot;

  // Mohr-Coulomb criterion tau = c + sigma tan(phi') (Kittu Sect. 3.1), so phi' = atan(slope).
  return MohrCoulombFit{rad_to_deg(std::atan(slope)), cohesion, r2, n};
}

double secant_phi_deg(double sigma, double tau) {
  if (!std::isfinite(sigma) || !std::isfinite(tau) || !(sigma > 0.0))
    throw InputError("secant_phi_deg: need a finite sigma > 0 and a finite tau, got sigma = " +
                     fmt(sigma) + " kPa, tau = " + fmt(tau) + " kPa");
  // Secant angle: Mohr-Coulomb with c = 0 through one point, phi' = atan(tau / sigma).
  return rad_to_deg(std::atan(tau / sigma));
}

}  // namespace analysis
