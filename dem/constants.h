#pragma once
// Mathematical constants and the pair mixing rules of the contact law, shared by every room
// (self-contained: tests/tools/check_rooms.py lets any room include it). The functions are
// inline so that each caller keeps the floating-point evaluation it had when the formula
// was written at its own site.
#include <cmath>

namespace dem {

inline constexpr double kPi = 3.14159265358979323846;

// Effective modulus of two bodies in contact (Hertz; design.md section 4):
// 1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j. E = +infinity (a rigid body) drops its term.
inline double effective_modulus(double e_i, double nu_i, double e_j, double nu_j) {
  return 1.0 / ((1.0 - nu_i * nu_i) / e_i + (1.0 - nu_j * nu_j) / e_j);
}

// Effective shear modulus (Mindlin; design.md section 4):
// 1/G* = 2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j.
inline double effective_shear_modulus(double e_i, double nu_i, double e_j, double nu_j) {
  return 1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j);
}

// Harmonic mean 2ab/(a+b), the mixing rule for the restitution and friction of unlike
// materials; 0 when a + b <= 0.
inline double harmonic_mean(double a, double b) { return (a + b) > 0.0 ? 2.0 * a * b / (a + b) : 0.0; }

// beta = ln(e) / sqrt(ln(e)^2 + pi^2) of the restitution e in (0, 1] (LIGGGHTS Hertz
// damping; design.md section 4); -beta is the damping ratio of the contact oscillator.
inline double restitution_beta(double e) {
  const double le = std::log(e);
  return le / std::sqrt(le * le + kPi * kPi);
}

}  // namespace dem
