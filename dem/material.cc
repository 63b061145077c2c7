#include "dem/material.h"

#include <cmath>
#include <sstream>

#include "dem/constants.h"
#include "dem/errors.h"

namespace dem {

namespace {
void check_range(const std::string& mat, const char* what, double v, double lo, double hi,
                 bool lo_open, bool hi_open = false) {
  const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (!ok) {
    std::ostringstream s;
    s << "material '" << mat << "': " << what << " = " << v << " is outside the allowed range "
      << (lo_open ? "(" : "[") << lo << ", " << hi << (hi_open ? ")" : "]");
    throw InputError(s.str());
  }
}
}  // namespace

double hertz_damping_factor(double e) {
  if (e >= 1.0) return 0.0;
  return -2.0 * std::sqrt(5.0 / 6.0) * restitution_beta(e);
}

int MaterialTable::add(const Material& m) {
  // E = +infinity marks a rigid body: its compliance terms vanish from E* and G*.
  if (!std::isinf(m.youngs_modulus))
    check_range(m.name, "Young's modulus (Pa)", m.youngs_modulus, 0.0, 1e15, true);
  // nu = 0.5 is an incompressible solid: no grain or plate material is, and the FE plates
  // (lambda = E nu / ((1 + nu)(1 - 2 nu))) cannot take it.
  check_range(m.name, "Poisson's ratio", m.poisson_ratio, -1.0, 0.5, true, true);
  check_range(m.name, "density (kg/m3)", m.density, 0.0, 1e6, false);
  check_range(m.name, "restitution", m.restitution, 0.0, 1.0, true);
  check_range(m.name, "friction", m.friction, 0.0, 1e3, false);
  check_range(m.name, "rolling friction", m.rolling_friction, 0.0, 1e3, false);
  materials_.push_back(m);
  n_ = static_cast<int>(materials_.size());
  std::vector<std::optional<PairProperties>> o(n_ * n_);
  for (int i = 0; i < n_ - 1; ++i)
    for (int j = 0; j < n_ - 1; ++j) o[i * n_ + j] = overrides_[i * (n_ - 1) + j];
  overrides_ = std::move(o);
  return n_ - 1;
}

void MaterialTable::set_pair(int i, int j, const PairProperties& p) {
  if (i < 0 || j < 0 || i >= n_ || j >= n_) throw InputError("material pair index out of range");
  const std::string name = materials_[i].name + "/" + materials_[j].name;
  check_range(name, "restitution", p.restitution, 0.0, 1.0, true);
  check_range(name, "friction", p.friction, 0.0, 1e3, false);
  check_range(name, "rolling friction", p.rolling_friction, 0.0, 1e3, false);
  overrides_[i * n_ + j] = p;
  overrides_[j * n_ + i] = p;
}

int MaterialTable::find(const std::string& name) const {
  for (int i = 0; i < n_; ++i)
    if (materials_[i].name == name) return i;
  return -1;
}

void MaterialTable::finalize() {
  coeff_.assign(n_ * n_, PairCoefficients{});
  for (int i = 0; i < n_; ++i) {
    for (int j = 0; j < n_; ++j) {
      const Material& a = materials_[i];
      const Material& b = materials_[j];
      PairCoefficients& c = coeff_[i * n_ + j];
      c.e_star = effective_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
      c.g_star = effective_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
      PairProperties p;
      if (overrides_[i * n_ + j]) {
        p = *overrides_[i * n_ + j];
      } else {
        p.restitution = i == j ? a.restitution : harmonic_mean(a.restitution, b.restitution);
        p.friction = i == j ? a.friction : harmonic_mean(a.friction, b.friction);
        p.rolling_friction =
            i == j ? a.rolling_friction : harmonic_mean(a.rolling_friction, b.rolling_friction);
      }
      c.restitution = p.restitution;
      c.damping = hertz_damping_factor(p.restitution);
      c.friction = p.friction;
      c.rolling_friction = p.rolling_friction;
    }
  }
}

void MaterialTable::set_friction_now(int i, int j, double mu) {
  if (coeff_.empty()) throw std::logic_error("MaterialTable::set_friction_now before finalize");
  if (i < 0 || j < 0 || i >= n_ || j >= n_) throw InputError("material pair index out of range");
  check_range(materials_[i].name + "/" + materials_[j].name, "friction", mu, 0.0, 1e3, false);
  coeff_[i * n_ + j].friction = mu;
  coeff_[j * n_ + i].friction = mu;
}

}  // namespace dem
