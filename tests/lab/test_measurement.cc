// Measurement spheres (void ratio, average stress) and displacement profiles against lattice
// packings with known solid fractions, uniformly loaded lattices and synthetic shear fields.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include "dem/constants.h"
#include "dem/errors.h"
#include "lab/measurement.h"

using namespace dem;

namespace {

constexpr double kDensity = 7780.0;  // kg/m3, steel (value irrelevant here)

double ball_volume(double r) {
  return 4.0 / 3.0 * kPi * r * r * r;
}

// Simple cubic lattice of spheres of radius r, spacing d, indices -n..n in each direction.
ParticleData simple_cubic(double r, double d, int n) {
  ParticleData p;
  std::int64_t id = 0;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) p.add(id++, Vec3{i * d, j * d, k * d}, r, kDensity, 0);
  return p;
}

// Face-centred cubic lattice, lattice constant a, touching spheres of radius a / (2 sqrt 2),
// unit cells -n..n in each direction.
ParticleData fcc(double a, int n) {
  const double r = a / (2.0 * std::sqrt(2.0));
  const Vec3 basis[4] = {{0, 0, 0}, {0, 0.5, 0.5}, {0.5, 0, 0.5}, {0.5, 0.5, 0}};
  ParticleData p;
  std::int64_t id = 0;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k)
        for (const Vec3& b : basis)
          p.add(id++, (Vec3{1.0 * i, 1.0 * j, 1.0 * k} + b) * a, r, kDensity, 0);
  return p;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// sphere_intersection_volume

TEST(SphereIntersection, ContainedAndDisjoint) {
  const double R = 2.0e-3, r = 0.7e-3;
  // d = 0 and any d <= R - r: the smaller sphere (relative 1e-15).
  EXPECT_NEAR(sphere_intersection_volume(R, r, 0.0), ball_volume(r), 1e-15 * ball_volume(r));
  EXPECT_NEAR(sphere_intersection_volume(r, R, 0.0), ball_volume(r), 1e-15 * ball_volume(r));
  EXPECT_NEAR(sphere_intersection_volume(R, r, R - r), ball_volume(r), 1e-15 * ball_volume(r));
  // d >= R + r: exactly 0.
  EXPECT_EQ(sphere_intersection_volume(R, r, R + r), 0.0);
  EXPECT_EQ(sphere_intersection_volume(R, r, 10.0 * R), 0.0);
  // Continuous at both limits (relative 1e-9 for a 1e-12 relative step in d).
  const double eps = 1e-12 * R;
  EXPECT_NEAR(sphere_intersection_volume(R, r, R - r + eps), ball_volume(r), 1e-9 * ball_volume(r));
  EXPECT_NEAR(sphere_intersection_volume(R, r, R + r - eps), 0.0, 1e-9 * ball_volume(r));
  EXPECT_THROW(sphere_intersection_volume(-1.0, r, 0.0), std::invalid_argument);
}

TEST(SphereIntersection, EqualSpheresClosedForm) {
  // Equal spheres: V = pi (4R + d)(2R - d)^2 / 12, relative 1e-12.
  const double R = 1.3e-3;
  for (double t : {1e-6, 0.1, 0.5, 1.0, 1.5, 1.999}) {
    const double d = t * R;
    const double expect = kPi * (4.0 * R + d) * (2.0 * R - d) * (2.0 * R - d) / 12.0;
    EXPECT_NEAR(sphere_intersection_volume(R, R, d), expect, 1e-12 * expect) << "d/R = " << t;
  }
}

TEST(SphereIntersection, UnequalSpheresAgainstCapsAndMonteCarlo) {
  const double R = 1.0, r = 0.6, d = 1.1;
  // Sum of two spherical caps V_cap(h) = pi h^2 (3 rho - h) / 3 with heights
  // h_R = (r - R + d)(r + R - d) / (2 d), h_r = (R - r + d)(R + r - d) / (2 d); relative 1e-12.
  const double hR = (r - R + d) * (r + R - d) / (2.0 * d);
  const double hr = (R - r + d) * (R + r - d) / (2.0 * d);
  const double caps = kPi * hR * hR * (3.0 * R - hR) / 3.0 + kPi * hr * hr * (3.0 * r - hr) / 3.0;
  const double v = sphere_intersection_volume(R, r, d);
  EXPECT_NEAR(v, caps, 1e-12 * caps);
  EXPECT_NEAR(sphere_intersection_volume(r, R, d), v, 1e-12 * v);  // symmetric in R, r
  // Monte Carlo in the cube around the smaller sphere, 4e6 samples: relative 1 % (the
  // standard error is about 0.1 %).
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-r, r);
  const std::size_t n = 4000000;
  std::size_t hit = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 q{d + u(rng), u(rng), u(rng)};  // small sphere centred at (d, 0, 0)
    if (norm2(q) < R * R && norm2(q - Vec3{d, 0, 0}) < r * r) ++hit;
  }
  const double mc = 8.0 * r * r * r * static_cast<double>(hit) / static_cast<double>(n);
  std::printf("lens volume %.6f, caps %.6f, Monte Carlo %.6f\n", v, caps, mc);
  EXPECT_NEAR(mc, v, 0.01 * v);
}

// ---------------------------------------------------------------------------------------
// Void ratio

TEST(MeasurementSphere, FccVoidRatio) {
  // FCC packing fraction pi / (3 sqrt 2), so e = 3 sqrt 2 / pi - 1 = 0.3505; within 1 %.
  const double a = 2.0e-3;
  const double r = a / (2.0 * std::sqrt(2.0));
  const ParticleData p = fcc(a, 6);
  const MeasurementSphere s{Vec3{0.31, 0.17, 0.43} * a, 6.0 * 2.0 * r};
  const SphereMeasurement m = measure(s, p, {});
  const double e = 3.0 * std::sqrt(2.0) / kPi - 1.0;
  std::printf("FCC: e = %.5f (lattice %.5f), n = %.5f, %zu centres inside\n", m.void_ratio, e,
              m.porosity, m.n_particles_in);
  EXPECT_NEAR(m.void_ratio, e, 0.01 * e);
  EXPECT_NEAR(m.porosity, m.void_ratio / (1.0 + m.void_ratio), 1e-12);  // n = e / (1 + e)
  EXPECT_GT(m.n_particles_in, 0u);
}

TEST(MeasurementSphere, SimpleCubicVoidRatio) {
  // Simple cubic packing fraction pi / 6, so e = 6 / pi - 1 = 0.9099; within 1 %.
  const double r = 1.0e-3, d = 2.0 * r;
  const ParticleData p = simple_cubic(r, d, 14);
  const MeasurementSphere s{Vec3{0.37, -0.21, 0.13} * r, 6.0 * d};
  const SphereMeasurement m = measure(s, p, {});
  const double e = 6.0 / kPi - 1.0;
  std::printf("simple cubic: e = %.5f (lattice %.5f), %zu centres inside\n", m.void_ratio, e,
              m.n_particles_in);
  EXPECT_NEAR(m.void_ratio, e, 0.01 * e);
}

TEST(MeasurementSphere, EmptySphere) {
  ParticleData p;
  p.add(0, Vec3{1.0, 0.0, 0.0}, 1e-3, kDensity, 0);
  const SphereMeasurement m = measure({Vec3{}, 0.01}, p, {});
  EXPECT_TRUE(std::isinf(m.void_ratio));
  EXPECT_EQ(m.porosity, 1.0);
  EXPECT_EQ(m.n_particles_in, 0u);
  for (double v : m.stress) EXPECT_EQ(v, 0.0);
  EXPECT_THROW(measure({Vec3{}, 0.0}, p, {}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Average stress

TEST(MeasurementSphere, UniformlyLoadedSimpleCubicLattice) {
  // Touching spheres, spacing d = 2 r. Each pair contact along axis k carries a compressive
  // normal force F_k (the force on the particle at a points from b to a); x contacts also
  // carry a tangential force T along y and y contacts T along x, so that every particle is in
  // force and moment equilibrium. Applied stress, compression positive (the negative of the
  // Cauchy stress): diag(F1, F2, F3) / d^2 with sigma_xy = sigma_yx = -T / d^2. Within 2 %.
  const double r = 1.0e-3, d = 2.0 * r;
  const int n = 8;
  const ParticleData p = simple_cubic(r, d, n);
  const double F[3] = {1.0, 2.0, 3.0}, T = 0.5;  // N
  std::vector<ContactForceRecord> records;
  auto index = [n](int i, int j, int k) {
    return static_cast<std::size_t>(((i + n) * (2 * n + 1) + (j + n)) * (2 * n + 1) + (k + n));
  };
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) {
        const std::size_t ia = index(i, j, k);
        if (i < n) {
          records.push_back(
              {p.position(ia), p.position(index(i + 1, j, k)), {-F[0], 0, 0}, {0, T, 0}, -1});
        }
        if (j < n) {
          records.push_back(
              {p.position(ia), p.position(index(i, j + 1, k)), {0, -F[1], 0}, {T, 0, 0}, -1});
        }
        if (k < n) {
          records.push_back(
              {p.position(ia), p.position(index(i, j, k + 1)), {0, 0, -F[2]}, {0, 0, 0}, -1});
        }
      }
  const MeasurementSphere s{Vec3{0.37, -0.21, 0.13} * r, 4.0 * d};
  const SphereMeasurement m = measure(s, p, records);
  const double area = d * d;
  const double expect[9] = {F[0] / area, -T / area, 0.0, -T / area,  F[1] / area,
                            0.0,         0.0,       0.0, F[2] / area};
  std::printf(
      "lattice stress (kPa): xx %.3f yy %.3f zz %.3f xy %.3f (applied %.1f %.1f %.1f "
      "%.1f), asymmetry %.3g Pa, 1 - n = %.5f (lattice %.5f), %zu inside, %zu contacts\n",
      m.stress[0] / 1e3, m.stress[4] / 1e3, m.stress[8] / 1e3, m.stress[1] / 1e3, expect[0] / 1e3,
      expect[4] / 1e3, expect[8] / 1e3, expect[1] / 1e3, m.stress_asymmetry, 1.0 - m.porosity,
      kPi / 6.0, m.n_particles_in, m.n_contacts);
  const double scale = F[2] / area;
  for (int c = 0; c < 9; ++c) {
    const double tol = expect[c] != 0.0 ? 0.02 * std::fabs(expect[c]) : 1e-12 * scale;
    EXPECT_NEAR(m.stress[c], expect[c], tol) << "component " << c;
  }
  EXPECT_LT(m.stress_asymmetry, 1e-12 * scale);
  // The only deviation is the measured solid fraction: stress = applied (1 - n) / (pi / 6).
  const double ratio = (1.0 - m.porosity) / (kPi / 6.0);
  EXPECT_NEAR(m.stress[0], expect[0] * ratio, 1e-10 * expect[0]);
}

TEST(MeasurementSphere, PairContactPointAndReaction) {
  // Two overlapping spheres of unequal radii; the measurement sphere holds one centre only.
  // Contact point at r_a - overlap / 2 from a; the particle at b takes the reaction.
  const double ra = 1.0e-3, rb = 0.6e-3, overlap = 0.1e-3, F = 2.0;
  const double dist = ra + rb - overlap;
  ParticleData p;
  p.add(0, Vec3{0, 0, 0}, ra, kDensity, 0);
  p.add(1, Vec3{dist, 0, 0}, rb, kDensity, 0);
  const std::vector<ContactForceRecord> rec = {
      {p.position(0), p.position(1), {-F, 0, 0}, {0, 0, 0}, -1}};
  for (int which = 0; which < 2; ++which) {
    const double rp = which == 0 ? ra : rb;
    const MeasurementSphere s{p.position(which), 1.2 * ra};
    const SphereMeasurement m = measure(s, p, rec);
    ASSERT_EQ(m.n_particles_in, 1u);
    ASSERT_EQ(m.n_contacts, 1u);
    const double v_solid =
        sphere_intersection_volume(s.radius, ra, norm(p.position(0) - s.centre)) +
        sphere_intersection_volume(s.radius, rb, norm(p.position(1) - s.centre));
    const double solid_fraction = v_solid / ball_volume(s.radius);
    // sigma_xx = (1 - n) / V_p * (r_p - overlap / 2) F, relative 1e-12.
    const double expect = solid_fraction / ball_volume(rp) * (rp - 0.5 * overlap) * F;
    EXPECT_NEAR(m.solid_volume, v_solid, 1e-12 * v_solid);
    EXPECT_NEAR(m.stress[0], expect, 1e-12 * expect) << "centre of particle " << which;
    for (int c = 1; c < 9; ++c) EXPECT_NEAR(m.stress[c], 0.0, 1e-12 * expect);
  }
}

TEST(MeasurementSphere, WallContactsActOnParticleAtA) {
  // One particle pressed by F between a floor and a cap (contact points b = centre -/+ r z);
  // measurement sphere around it: sigma_zz = (V_p / V) (2 r F) / V_p = 2 r F / V, 1e-12.
  const double r = 1.0e-3, F = 5.0;
  ParticleData p;
  p.add(0, Vec3{0.1e-3, 0.2e-3, 0.3e-3}, r, kDensity, 0);
  const Vec3 c = p.position(0);
  const std::vector<ContactForceRecord> rec = {{c, c - Vec3{0, 0, r}, {0, 0, F}, {0, 0, 0}, 0},
                                               {c, c + Vec3{0, 0, r}, {0, 0, -F}, {0, 0, 0}, 1}};
  const MeasurementSphere s{Vec3{}, 3.0 * r};
  const SphereMeasurement m = measure(s, p, rec);
  const double expect = 2.0 * r * F / ball_volume(s.radius);
  EXPECT_NEAR(m.stress[8], expect, 1e-12 * expect);
  EXPECT_NEAR(m.stress[0], 0.0, 1e-12 * expect);
  EXPECT_EQ(m.n_contacts, 2u);
  EXPECT_NEAR(m.void_ratio, ball_volume(s.radius) / ball_volume(r) - 1.0, 1e-9);
}

TEST(MeasurementSphere, UnmatchedRecordThrows) {
  ParticleData p;
  p.add(0, Vec3{0, 0, 0}, 1e-3, kDensity, 0);
  const std::vector<ContactForceRecord> rec = {
      {Vec3{1e-9, 0, 0}, Vec3{0, 0, -1e-3}, {0, 0, 1}, {0, 0, 0}, 0}};
  EXPECT_THROW(measure({Vec3{}, 5e-3}, p, rec), std::invalid_argument);
  // A record far from the sphere is ignored.
  EXPECT_NO_THROW(measure({Vec3{1.0, 0, 0}, 5e-3}, p, rec));
}

TEST(MeasurementSphere, DefaultSpheresFitTheReferenceBox) {
  const double D = 63.5e-3, H = 31.75e-3, z = 0.5 * H;
  const std::vector<MeasurementSphere> s = default_measurement_spheres(D, H, z);
  ASSERT_EQ(s.size(), 5u);
  for (const MeasurementSphere& m : s) {
    EXPECT_EQ(m.radius, 0.012);
    EXPECT_EQ(m.centre.z, z);
    EXPECT_LE(std::hypot(m.centre.x, m.centre.y) + m.radius, 0.5 * D);
  }
  EXPECT_EQ(norm(s[0].centre - Vec3{0, 0, z}), 0.0);  // msphere1: specimen centre
  EXPECT_GT(s[1].centre.x, 0.0);                      // msphere2: leading edge (+x)
  EXPECT_LT(s[2].centre.x, 0.0);                      // msphere3: trailing edge (-x)
  EXPECT_THROW(default_measurement_spheres(30e-3, H, z), InputError);
  EXPECT_THROW(default_measurement_spheres(D, H, 5e-3), InputError);
  EXPECT_THROW(default_measurement_spheres(-D, H, z), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Displacement profiles

TEST(DisplacementProfile, SimpleShearField) {
  // u_x = gamma z, u_y = 1e-5 m; particles placed symmetrically about each bin centre, so the
  // bin means are gamma z_centre exactly up to rounding: 1e-12 m.
  const double z_min = 0.0, z_max = 10e-3, gamma = 0.05;
  const int bins = 10;
  const double w = (z_max - z_min) / bins;
  std::vector<Vec3> before, after;
  for (int k = 0; k < bins; ++k) {
    const double zc = z_min + (k + 0.5) * w;
    for (double o : {-0.4, -0.2, 0.0, 0.2, 0.4})
      for (double x : {-1e-3, 2e-3}) {
        const Vec3 q{x, 0.5e-3, zc + o * w};
        before.push_back(q);
        after.push_back(q + Vec3{gamma * q.z, 1e-5, 0.0});
      }
  }
  // Outside the range: ignored.
  before.push_back({0, 0, z_max + 1e-3});
  after.push_back({1, 1, 1});
  const std::vector<ProfileBin> prof = displacement_profile(before, after, z_min, z_max, bins);
  ASSERT_EQ(prof.size(), static_cast<std::size_t>(bins));
  for (int k = 0; k < bins; ++k) {
    const double zc = 0.5 * (prof[k].z_low + prof[k].z_high);
    EXPECT_EQ(prof[k].count, 10u);
    EXPECT_NEAR(prof[k].z_low, z_min + k * w, 1e-15);
    EXPECT_NEAR(prof[k].mean_displacement.x, gamma * zc, 1e-12);
    EXPECT_NEAR(prof[k].mean_displacement.y, 1e-5, 1e-12);
    EXPECT_NEAR(prof[k].mean_displacement.z, 0.0, 1e-12);
  }
  EXPECT_EQ(prof.back().z_high, z_max);
}

TEST(DisplacementProfile, EdgesAndErrors) {
  const std::vector<Vec3> before = {{0, 0, 0.0}, {0, 0, 1.0}};
  const std::vector<Vec3> after = {{1, 0, 0.0}, {3, 0, 1.0}};
  const std::vector<ProfileBin> prof = displacement_profile(before, after, 0.0, 1.0, 4);
  EXPECT_EQ(prof[0].count, 1u);  // z = z_min: bottom bin
  EXPECT_EQ(prof[3].count, 1u);  // z = z_max: top bin
  EXPECT_EQ(prof[1].count, 0u);
  EXPECT_EQ(prof[1].mean_displacement.x, 0.0);
  EXPECT_EQ(prof[3].mean_displacement.x, 3.0);
  EXPECT_THROW(displacement_profile(before, {after[0]}, 0.0, 1.0, 4), std::invalid_argument);
  EXPECT_THROW(displacement_profile(before, after, 0.0, 1.0, 0), std::invalid_argument);
  EXPECT_THROW(displacement_profile(before, after, 1.0, 1.0, 4), std::invalid_argument);
}

TEST(DisplacementProfile, PositionsById) {
  ParticleData p;
  p.add(7, Vec3{7, 0, 0}, 1e-3, kDensity, 0);
  p.add(-2, Vec3{-2, 0, 0}, 1e-3, kDensity, 0);
  p.add(3, Vec3{3, 0, 0}, 1e-3, kDensity, 0);
  const std::vector<Vec3> q = positions_by_id(p);
  ASSERT_EQ(q.size(), 3u);
  EXPECT_EQ(q[0].x, -2.0);
  EXPECT_EQ(q[1].x, 3.0);
  EXPECT_EQ(q[2].x, 7.0);
  p.add(3, Vec3{9, 0, 0}, 1e-3, kDensity, 0);
  EXPECT_THROW(positions_by_id(p), std::invalid_argument);
}
