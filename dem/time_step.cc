#include "dem/time_step.h"
#include "dem/constants.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "dem/errors.h"

namespace dem {

double rayleigh_time_step(const ParticleData& p, const MaterialTable& materials) {
  double dt = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    const Material& m = materials.material(p.material[i]);
    const double rho = p.mass[i] / (4.0 / 3.0 * kPi * std::pow(p.radius[i], 3));
    // dt_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766)
    const double t = kPi * p.radius[i] * std::sqrt(rho / m.shear_modulus()) /
                     (0.1631 * m.poisson_ratio + 0.8766);
    dt = std::min(dt, t);
  }
  return dt;
}

double choose_time_step(double requested, double safety_factor, double dt_rayleigh,
                        const char* entry_name) {
  if (!(safety_factor > 0.0 && safety_factor <= 1.0)) {
    std::ostringstream s;
    s << "time step safety factor = " << safety_factor << " is outside the allowed range (0, 1]";
    throw InputError(s.str());
  }
  if (requested <= 0.0) return safety_factor * dt_rayleigh;
  if (requested > dt_rayleigh) {
    std::ostringstream s;
    s << entry_name << " = " << requested << " s exceeds the Rayleigh time step " << dt_rayleigh
      << " s of the smallest particle; the allowed range is (0, " << dt_rayleigh
      << "] (0 selects " << safety_factor << " x the Rayleigh step)";
    throw InputError(s.str());
  }
  return requested;
}

}  // namespace dem
