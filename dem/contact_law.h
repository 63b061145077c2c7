#pragma once
// Stateless contact kernels. History (accumulated tangential displacement, rolling spring
// torque) is owned by the caller and stored beside the neighbour list or wall contact list.
#include <algorithm>
#include <cmath>
#include <limits>

#include "dem/material.h"
#include "dem/vec3.h"

namespace dem {

enum class RollingModel { none, constant_torque, epsd };

// The contact laws (the model table at the end of this file lists them with their names).
enum class ContactModel { hertz_mindlin, linear };

struct ContactOptions {
  ContactModel model = ContactModel::hertz_mindlin;
  // Linear spring-dashpot: normal stiffness k_n (N/m) and k_t / k_n. The default ratio 2/7
  // gives a solid sphere equal normal and tangential periods (the tangential spring acts on
  // the effective mass m I / (I + m r^2) = 2/7 m of the rolling sphere).
  double normal_stiffness = 1e6;
  double stiffness_ratio = 2.0 / 7.0;
  RollingModel rolling = RollingModel::none;
  // Number of history doubles per contact: 3 tangential, +3 rolling spring for EPSD.
  int history_size() const { return rolling == RollingModel::epsd ? 6 : 3; }
  // Why these options cannot run (nullptr: they can).
  const char* problem() const {
    if (model == ContactModel::linear && !(normal_stiffness > 0.0 && normal_stiffness < 1e300))
      return "linear contact model: the normal stiffness must be positive and finite";
    if (model == ContactModel::linear && !(stiffness_ratio >= 0.0 && stiffness_ratio < 1e300))
      return "linear contact model: the tangential stiffness ratio must be >= 0 and finite";
    return nullptr;
  }
};

struct ContactForce {
  Vec3 normal;      // normal force on body i (N)
  Vec3 tangential;  // tangential force on body i (N)
  double kn = 0.0;       // normal stiffness k_n at this overlap (N/m), used by rolling resistance
  double gamma_n = 0.0;  // normal damping coefficient (N s/m)
};

#if defined(__GNUC__)
#define DEM_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define DEM_ALWAYS_INLINE inline
#endif

// Smallest positive normal double: the floor of a denominator that is zero only where the
// quotient is not used (keeps the branch-free kernel free of 0/0).
constexpr double kTinyPositive = std::numeric_limits<double>::min();

// The tangential force with history (both laws): the stored spring s is rotated into the
// current tangent plane, extended by v_t dt, and the force -k_t s - gamma_t v_t is limited by
// Coulomb's |F_t| <= mu |F_n|, the spring truncated while sliding. Branch-free.
//   st, gamma_t: tangential stiffness k_t (N/m) and damping (N s/m);  fn: normal force F_n
//   vt: tangential velocity;  s: spring (in/out);  ft: tangential force on body i (out)
DEM_ALWAYS_INLINE void tangential_history_force(double st, double gamma_t, double friction,
                                                double fn, double nx, double ny, double nz,
                                                double vtx, double vty, double vtz, double dt,
                                                double& sx, double& sy, double& sz,
                                                double& ftx, double& fty, double& ftz) {
  // Rotate the stored spring into the current tangent plane, keeping its length:
  // xi <- (xi - (xi.n) n) |xi| / |xi - (xi.n) n| (a zero spring stays zero).
  const double s2_old = sx * sx + sy * sy + sz * sz;
  const double sdn = sx * nx + sy * ny + sz * nz;
  double px = sx - nx * sdn, py = sy - ny * sdn, pz = sz - nz * sdn;
  const double s2_new = px * px + py * py + pz * pz;
  const double keep = std::sqrt(s2_old / std::max(s2_new, kTinyPositive));
  px *= keep; py *= keep; pz *= keep;
  px += vtx * dt; py += vty * dt; pz += vtz * dt;  // xi += v_t dt

  // Spring force; Coulomb limit |F_t| <= mu |F_n| with the spring truncated on sliding:
  // sliding: F_t = mu |F_n| (-xi/|xi|), xi = -F_t / k_t; sticking: F_t = -k_t xi - gamma_t v_t.
  double fx = px * (-st), fy = py * (-st), fz = pz * (-st);
  const double ft_spring = st * std::sqrt(px * px + py * py + pz * pz);
  const double ft_max = friction * std::fabs(fn);
  const bool sliding = ft_spring > ft_max;  // implies ft_spring > 0 (ft_max >= 0)
  const double cut = ft_max / std::max(ft_spring, kTinyPositive);
  const double inv_st = -1.0 / st;
  const double slx = fx * cut, sly = fy * cut, slz = fz * cut;
  ftx = sliding ? slx : fx - vtx * gamma_t;
  fty = sliding ? sly : fy - vty * gamma_t;
  ftz = sliding ? slz : fz - vtz * gamma_t;
  sx = sliding ? slx * inv_st : px;
  sy = sliding ? sly * inv_st : py;
  sz = sliding ? slz * inv_st : pz;
}

// Hertz-Mindlin with tangential history, as LIGGGHTS "hertz tangential history"
// (design.md section 4), in scalar components and without branches, so that a loop over
// contacts that calls it can be vectorised. Body i is the particle; j the other particle
// or the wall.
//   e_star, g_star, damping, friction: the pair's PairCoefficients
//   r_eff, m_eff: R*, m*;  overlap: delta > 0
//   n:     unit normal pointing from j to i
//   v:     velocity of i's surface relative to j's at the contact point
//   s:     accumulated tangential displacement xi (in/out)
// Returns the normal force magnitude F_n (along n) and the tangential force ft on i,
// and k_n and gamma_n (used by rolling resistance and wall servo gains).
DEM_ALWAYS_INLINE void hertz_mindlin_components(
    double e_star, double g_star, double damping, double friction, double r_eff,
    double m_eff, double overlap, double nx, double ny, double nz, double vx, double vy,
    double vz, double dt, double& sx, double& sy, double& sz, double& fn_mag, double& ftx,
    double& fty, double& ftz, double& kn_out, double& gamma_n_out) {
  const double sqrt_rd = std::sqrt(r_eff * overlap);
  const double kn = (4.0 / 3.0) * e_star * sqrt_rd;  // k_n = 4/3 E* sqrt(R* delta)
  const double sn = 2.0 * e_star * sqrt_rd;          // S_n = 2 E* sqrt(R* delta)
  const double st = 8.0 * g_star * sqrt_rd;          // S_t = k_t = 8 G* sqrt(R* delta)
  const double gamma_n = damping * std::sqrt(sn * m_eff);  // -2 sqrt(5/6) beta sqrt(S_n m*)
  const double gamma_t = damping * std::sqrt(st * m_eff);  // -2 sqrt(5/6) beta sqrt(S_t m*)

  const double vn = vx * nx + vy * ny + vz * nz;
  const double fn = kn * overlap - gamma_n * vn;  // F_n = k_n delta - gamma_n v_n
  const double vtx = vx - nx * vn, vty = vy - ny * vn, vtz = vz - nz * vn;  // v_t = v - v_n n
  tangential_history_force(st, gamma_t, friction, fn, nx, ny, nz, vtx, vty, vtz, dt, sx, sy, sz,
                           ftx, fty, ftz);
  fn_mag = fn;
  kn_out = kn;
  gamma_n_out = gamma_n;
}

// The laws as function objects with one call signature (that of hertz_mindlin_components),
// so that the pair loop (dem/simulation.cc) and the wall contacts (dem/walls.cc) take the
// law as a template parameter: chosen once per force computation by with_contact_law, with
// no branch on the model inside the loops over contacts. kTangentStiffness: dF_n/d(delta)
// over the k_n the law returns (the walls' servo stiffness).
struct HertzMindlinLaw {
  static constexpr double kTangentStiffness = 1.5;  // d(4/3 E* sqrt(R*) delta^3/2)/d(delta) = 3/2 k_n
  DEM_ALWAYS_INLINE void operator()(double e_star, double g_star, double damping, double friction,
                                    double r_eff, double m_eff, double overlap, double nx,
                                    double ny, double nz, double vx, double vy, double vz,
                                    double dt, double& sx, double& sy, double& sz, double& fn,
                                    double& ftx, double& fty, double& ftz, double& kn,
                                    double& gamma_n) const {
    hertz_mindlin_components(e_star, g_star, damping, friction, r_eff, m_eff, overlap, nx, ny, nz,
                             vx, vy, vz, dt, sx, sy, sz, fn, ftx, fty, ftz, kn, gamma_n);
  }
};

// Linear spring-dashpot with the tangential history of Hertz-Mindlin:
//   F_n = k_n delta - c_n v_n,  c_n = 2 zeta sqrt(k_n m*),  k_t = ratio k_n,  c_t = 2 zeta sqrt(k_t m*)
// with the damping ratio zeta = -beta of the pair's restitution e (dem/constants.h), for
// which the free contact oscillator m* delta'' + c_n delta' + k_n delta = 0 separates after
// t_c = pi / sqrt(k_n/m* - (c_n/2m*)^2) with e = exp(-zeta pi / sqrt(1 - zeta^2)).
// The pair's damping column holds Hertz's -2 sqrt(5/6) beta, so 2 zeta = damping sqrt(6/5).
struct LinearSpringDashpotLaw {
  static constexpr double kTangentStiffness = 1.0;
  double kn = 0.0;  // k_n (N/m)
  double kt = 0.0;  // k_t (N/m)
  DEM_ALWAYS_INLINE void operator()(double /*e_star*/, double /*g_star*/, double damping,
                                    double friction, double /*r_eff*/, double m_eff,
                                    double overlap, double nx, double ny, double nz, double vx,
                                    double vy, double vz, double dt, double& sx, double& sy,
                                    double& sz, double& fn_mag, double& ftx, double& fty,
                                    double& ftz, double& kn_out, double& gamma_n_out) const {
    const double two_zeta = damping * std::sqrt(6.0 / 5.0);
    const double gamma_n = two_zeta * std::sqrt(kn * m_eff);
    const double gamma_t = two_zeta * std::sqrt(kt * m_eff);
    const double vn = vx * nx + vy * ny + vz * nz;
    const double fn = kn * overlap - gamma_n * vn;
    const double vtx = vx - nx * vn, vty = vy - ny * vn, vtz = vz - nz * vn;
    tangential_history_force(kt, gamma_t, friction, fn, nx, ny, nz, vtx, vty, vtz, dt, sx, sy, sz,
                             ftx, fty, ftz);
    fn_mag = fn;
    kn_out = kn;
    gamma_n_out = gamma_n;
  }
};

// The same law on Vec3 arguments (walls, tests).
//   xi: accumulated tangential displacement (in/out, 3 doubles)
inline ContactForce hertz_mindlin(const PairCoefficients& c, double r_eff, double m_eff,
                                  double overlap, const Vec3& n, const Vec3& v_rel, double dt,
                                  double* xi) {
  double fn = 0.0, kn = 0.0, gamma_n = 0.0;
  Vec3 ft;
  hertz_mindlin_components(c.e_star, c.g_star, c.damping, c.friction, r_eff, m_eff, overlap,
                           n.x, n.y, n.z, v_rel.x, v_rel.y, v_rel.z, dt, xi[0], xi[1], xi[2],
                           fn, ft.x, ft.y, ft.z, kn, gamma_n);
  return {n * fn, ft, kn, gamma_n};
}

// Any law on Vec3 arguments (tests); xi as for hertz_mindlin.
template <typename Law>
ContactForce contact_force(const Law& law, const PairCoefficients& c, double r_eff, double m_eff,
                           double overlap, const Vec3& n, const Vec3& v_rel, double dt, double* xi) {
  double fn = 0.0, kn = 0.0, gamma_n = 0.0;
  Vec3 ft;
  law(c.e_star, c.g_star, c.damping, c.friction, r_eff, m_eff, overlap, n.x, n.y, n.z, v_rel.x,
      v_rel.y, v_rel.z, dt, xi[0], xi[1], xi[2], fn, ft.x, ft.y, ft.z, kn, gamma_n);
  return {n * fn, ft, kn, gamma_n};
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

// The model table. A new contact model is a law above (a function object with the call
// signature of HertzMindlinLaw), a ContactModel value, its row here (its .prm name for
// Time/contact model) and its case in with_contact_law; parameters of its own are
// ContactOptions fields with their .prm entries in io/parameters.cc.
struct ContactModelName {
  ContactModel model;
  const char* name;
};
inline constexpr ContactModelName kContactModels[] = {
    {ContactModel::hertz_mindlin, "hertz-mindlin"},
    {ContactModel::linear, "linear"},
};

// Calls f(law) with the law of o.model: the one place where the model is chosen, once per
// force computation (the pair loop and each wall), so that the loops over contacts are
// compiled for one law each.
template <typename F>
void with_contact_law(const ContactOptions& o, F&& f) {
  switch (o.model) {
    case ContactModel::linear:
      f(LinearSpringDashpotLaw{o.normal_stiffness, o.stiffness_ratio * o.normal_stiffness});
      return;
    case ContactModel::hertz_mindlin:
      break;
  }
  f(HertzMindlinLaw{});
}

}  // namespace dem
