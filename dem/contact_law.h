#pragma once
// Stateless contact kernels. History (accumulated tangential displacement, rolling spring
// torque) is owned by the caller and stored beside the neighbour list or wall contact list.
#include <cmath>

#include "dem/material.h"
#include "dem/vec3.h"

namespace dem {

enum class RollingModel { none, constant_torque, epsd };

struct ContactOptions {
  RollingModel rolling = RollingModel::none;
  // Number of history doubles per contact: 3 tangential, +3 rolling spring for EPSD.
  int history_size() const { return rolling == RollingModel::epsd ? 6 : 3; }
};

struct ContactForce {
  Vec3 normal;      // normal force on body i (N)
  Vec3 tangential;  // tangential force on body i (N)
  double kn = 0.0;       // normal stiffness k_n at this overlap (N/m), used by rolling resistance
  double gamma_n = 0.0;  // normal damping coefficient (N s/m)
};

// Hertz-Mindlin with tangential history, as LIGGGHTS "hertz tangential history"
// (design.md section 4). Body i is the particle; j the other particle or the wall.
//   n:       unit normal pointing from j to i
//   overlap: delta > 0
//   v_rel:   velocity of i's surface relative to j's at the contact point
//   xi:      accumulated tangential displacement (in/out, 3 doubles)
inline ContactForce hertz_mindlin(const PairCoefficients& c, double r_eff, double m_eff,
                                  double overlap, const Vec3& n, const Vec3& v_rel, double dt,
                                  double* xi) {
  const double sqrt_rd = std::sqrt(r_eff * overlap);
  const double kn = (4.0 / 3.0) * c.e_star * sqrt_rd;  // k_n = 4/3 E* sqrt(R* delta)
  const double sn = 2.0 * c.e_star * sqrt_rd;          // S_n = 2 E* sqrt(R* delta)
  const double st = 8.0 * c.g_star * sqrt_rd;          // S_t = k_t = 8 G* sqrt(R* delta)
  const double gamma_n = c.damping * std::sqrt(sn * m_eff);  // -2 sqrt(5/6) beta sqrt(S_n m*)
  const double gamma_t = c.damping * std::sqrt(st * m_eff);  // -2 sqrt(5/6) beta sqrt(S_t m*)

  const double vn = dot(v_rel, n);
  const double fn_mag = kn * overlap - gamma_n * vn;  // F_n = k_n delta - gamma_n v_n
  const Vec3 vt = v_rel - n * vn;

  // Rotate the stored spring into the current tangent plane, keeping its length.
  Vec3 s{xi[0], xi[1], xi[2]};
  const double s2_old = norm2(s);
  if (s2_old > 0.0) {
    s -= n * dot(s, n);
    const double s2_new = norm2(s);
    if (s2_new > 0.0) s *= std::sqrt(s2_old / s2_new);
  }
  s += vt * dt;  // xi += v_t dt

  // Spring force; Coulomb limit |F_t| <= mu |F_n| with the spring truncated on sliding.
  Vec3 ft = s * (-st);
  const double ft_spring = st * std::sqrt(norm2(s));
  const double ft_max = c.friction * std::fabs(fn_mag);
  if (ft_spring > ft_max) {
    if (ft_spring > 0.0) {
      ft *= ft_max / ft_spring;
      s = ft * (-1.0 / st);
    } else {
      ft = Vec3{};
    }
  } else {
    ft -= vt * gamma_t;  // F_t = -k_t xi - gamma_t v_t
  }
  xi[0] = s.x;
  xi[1] = s.y;
  xi[2] = s.z;
  return {n * fn_mag, ft, kn, gamma_n};
}

// Rolling resistance torque on body i (the torque on j is its negative).
//   omega_rel = omega_i - omega_j; only the part normal to n (rolling, not twisting) resists.
//   constant_torque: M = -mu_r R* |F_n| w/|w| (Ai et al. 2011, model A)
//   epsd: elastic-plastic spring-dashpot without the dashpot (Ai et al. 2011, model C):
//         k_r = 2.25 k_n mu_r^2 R*^2, M += -k_r w dt, |M| <= mu_r R* |F_n|
inline Vec3 rolling_torque(RollingModel model, double mu_r, double r_eff, double kn,
                           double fn_abs, const Vec3& n, const Vec3& omega_rel, double dt,
                           double* m_hist) {
  const Vec3 w = omega_rel - n * dot(omega_rel, n);
  const double m_max = mu_r * r_eff * fn_abs;
  if (model == RollingModel::constant_torque) {
    const double wn = norm(w);
    return wn > 0.0 ? w * (-m_max / wn) : Vec3{};
  }
  Vec3 m{m_hist[0], m_hist[1], m_hist[2]};
  m -= n * dot(m, n);
  const double kr = 2.25 * kn * mu_r * mu_r * r_eff * r_eff;
  m -= w * (kr * dt);
  const double mm = norm(m);
  if (mm > m_max && mm > 0.0) m *= m_max / mm;
  m_hist[0] = m.x;
  m_hist[1] = m.y;
  m_hist[2] = m.z;
  return m;
}

}  // namespace dem
