#pragma once
// Material table: per-material elastic and surface properties, and the per-pair contact
// coefficients derived from them (particle-particle and particle-wall pairs alike).
#include <optional>
#include <string>
#include <vector>

namespace dem {

struct Material {
  std::string name;
  double youngs_modulus = 0.0;  // E (Pa)
  double poisson_ratio = 0.0;   // nu (-)
  double density = 0.0;         // rho (kg/m3); unused for walls
  double restitution = 0.5;     // e (-), mixed per pair unless the pair is set explicitly
  double friction = 0.5;        // sliding friction coefficient mu (tangent), mixed per pair
  double rolling_friction = 0.0;  // rolling resistance coefficient mu_r (-), mixed per pair

  double shear_modulus() const { return youngs_modulus / (2.0 * (1.0 + poisson_ratio)); }
};

// Surface properties of one pair, set explicitly to override the mixing rule.
struct PairProperties {
  double restitution = 0.5;
  double friction = 0.5;
  double rolling_friction = 0.0;
};

// Coefficients used by the contact kernels for one material pair.
struct PairCoefficients {
  double e_star = 0.0;       // 1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j
  double g_star = 0.0;       // 1/G* = 2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j
  double damping = 0.0;      // -2 sqrt(5/6) beta, beta = ln e / sqrt(ln^2 e + pi^2)
  double friction = 0.0;     // mu
  double rolling_friction = 0.0;  // mu_r
  double restitution = 0.0;  // e, kept for reporting
};

class MaterialTable {
 public:
  // Adds a material and returns its index. Throws InputError on out-of-range properties.
  int add(const Material& m);
  // Overrides the mixing rule for the pair (i, j) (symmetric).
  void set_pair(int i, int j, const PairProperties& p);

  int size() const { return static_cast<int>(materials_.size()); }
  const Material& material(int i) const { return materials_.at(i); }
  int find(const std::string& name) const;  // -1 if absent

  // Computes all pair coefficients; call after the last add / set_pair.
  void finalize();
  const PairCoefficients& pair(int i, int j) const { return coeff_[i * n_ + j]; }
  // Changes the friction of a finalized pair (i, j) in place (e.g. reduced friction during
  // specimen preparation, restored afterwards).
  void set_friction_now(int i, int j, double mu);

 private:
  std::vector<Material> materials_;
  std::vector<std::optional<PairProperties>> overrides_;  // n x n, filled on demand
  std::vector<PairCoefficients> coeff_;
  int n_ = 0;
};

// beta = ln(e) / sqrt(ln(e)^2 + pi^2) (design.md section 4); returns -2 sqrt(5/6) beta.
double hertz_damping_factor(double restitution);

}  // namespace dem
