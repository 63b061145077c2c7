#include "lab/measurement.h"
#include "dem/constants.h"

#include "dem/errors.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace dem {

namespace {

constexpr double kMeasurementSphereRadius = 0.012;  // m, reference dissertation, Section 4.2

double sphere_volume(double r) {
  return 4.0 / 3.0 * kPi * r * r * r;
}  // V = 4/3 pi r^3

// Bit pattern of a position, so that record ends match particle centres exactly.
struct PositionKey {
  std::uint64_t x, y, z;
  bool operator==(const PositionKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

PositionKey key_of(const Vec3& v) {
  PositionKey k{};
  std::memcpy(&k.x, &v.x, sizeof(double));
  std::memcpy(&k.y, &v.y, sizeof(double));
  std::memcpy(&k.z, &v.z, sizeof(double));
  return k;
}

struct PositionKeyHash {
  std::size_t operator()(const PositionKey& k) const {
    // 64-bit mix (splitmix64 finaliser, Steele et al. 2014) of each coordinate, combined.
    auto mix = [](std::uint64_t h) {
      h ^= h >> 30;
      h *= 0xbf58476d1ce4e5b9ULL;
      h ^= h >> 27;
      h *= 0x94d049bb133111ebULL;
      h ^= h >> 31;
      return h;
    };
    return static_cast<std::size_t>(mix(k.x) ^ (mix(k.y) * 3) ^ (mix(k.z) * 7));
  }
};

std::string describe(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

}  // namespace

double sphere_intersection_volume(double R, double r, double d) {
  if (!(R >= 0.0) || !(r >= 0.0) || !(d >= 0.0))
    throw std::invalid_argument("sphere_intersection_volume: radii and distance must be >= 0");
  if (d >= R + r) return 0.0;
  if (d <= std::fabs(R - r)) return sphere_volume(std::min(R, r));
  // Lens volume V = pi (R + r - d)^2 (d^2 + 2 d r - 3 r^2 + 2 d R + 6 r R - 3 R^2) / (12 d)
  // (Weisstein, "Sphere-Sphere Intersection", MathWorld).
  const double g = R + r - d;
  return kPi * g * g * (d * d + 2.0 * d * (r + R) - 3.0 * (R - r) * (R - r)) / (12.0 * d);
}

SphereMeasurement measure(const MeasurementSphere& s, const ParticleData& p,
                          const std::vector<ContactForceRecord>& contacts) {
  if (!(s.radius > 0.0))
    throw std::invalid_argument("measure: measurement sphere radius must be positive");
  const std::size_t n_owned = p.n_owned();
  const std::size_t n_all = p.size();
  const double R = s.radius;
  const double R2 = R * R;
  auto inside = [&](const Vec3& x) { return norm2(x - s.centre) < R2; };

  SphereMeasurement m;

  // Solid volume cut by the sphere, particle volume of the particles with centres inside.
  double v_inside = 0.0;
  double r_max = 0.0;
  for (std::size_t i = 0; i < n_all; ++i) r_max = std::max(r_max, p.radius[i]);
  for (std::size_t i = 0; i < n_owned; ++i) {
    const Vec3 x = p.position(i);
    const double ri = p.radius[i];
    m.solid_volume += sphere_intersection_volume(R, ri, norm(x - s.centre));
    if (inside(x)) {
      ++m.n_particles_in;
      v_inside += sphere_volume(ri);
    }
  }
  const double v_sphere = sphere_volume(R);
  // Porosity n = 1 - V_solid / V and void ratio e = (V - V_solid) / V_solid.
  m.porosity = 1.0 - m.solid_volume / v_sphere;
  m.void_ratio = m.solid_volume > 0.0 ? (v_sphere - m.solid_volume) / m.solid_volume
                                      : std::numeric_limits<double>::infinity();

  // Lookup from centre position to index for every particle (ghosts included) that can touch
  // a particle whose centre lies inside: centre within R + 2 r_max (margin for rounding).
  const double reach = R + 2.5 * r_max;
  const double reach2 = reach * reach;
  std::unordered_map<PositionKey, std::uint32_t, PositionKeyHash> index_of;
  for (std::size_t i = 0; i < n_all; ++i) {
    const Vec3 x = p.position(i);
    if (norm2(x - s.centre) >= reach2) continue;
    if (!index_of.emplace(key_of(x), static_cast<std::uint32_t>(i)).second)
      throw std::invalid_argument("measure: two particles share the position " + describe(x));
  }
  auto find = [&](const Vec3& x) -> std::size_t {
    const auto it = index_of.find(key_of(x));
    if (it == index_of.end())
      throw std::invalid_argument("measure: contact record end " + describe(x) +
                                  " matches no particle centre (records from another state?)");
    return it->second;
  };

  // M_ij = sum over particles p inside, over their contacts c, of (x_c - x_p)_i F_j^(c,p).
  std::array<double, 9> M{};
  auto add = [&M](const Vec3& branch, const Vec3& f) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) M[3 * i + j] += branch[i] * f[j];
  };
  for (const ContactForceRecord& c : contacts) {
    const bool a_in = inside(c.a);
    const Vec3 f = c.normal_force + c.tangential_force;  // on the particle at a
    if (c.wall >= 0) {
      if (!a_in) continue;
      if (find(c.a) >= n_owned) continue;  // ghost: measured by its owner
      ++m.n_contacts;
      add(c.b - c.a, f);  // contact point b on the wall
      continue;
    }
    const bool b_in = inside(c.b);
    if (!a_in && !b_in) continue;
    const std::size_t ia = find(c.a), ib = find(c.b);
    const bool a_counts = a_in && ia < n_owned, b_counts = b_in && ib < n_owned;
    if (!a_counts && !b_counts) continue;
    ++m.n_contacts;
    const Vec3 ab = c.b - c.a;
    const double dist = norm(ab);
    const double ra = p.radius[ia], rb = p.radius[ib];
    // Contact point at the middle of the overlap: r_a - overlap / 2 from a along a -> b,
    // overlap = r_a + r_b - |b - a|, i.e. (|b - a| + r_a - r_b) / 2 from a.
    const Vec3 xc = dist > 0.0 ? c.a + ab * (0.5 * (dist + ra - rb) / dist) : c.a;
    if (a_counts) add(xc - c.a, f);
    if (b_counts) add(xc - c.b, -f);  // force on the particle at b is the reaction
  }

  if (v_inside > 0.0) {
    // PFC measurement sphere: sigma_ij = -(1 - n) / sum V_p * M_ij (Itasca PFC3D manual,
    // "Measurement logic"); with F the force on particle p and (x_c - x_p) pointing from p to
    // the contact, a compressive contact gives M < 0, so this sigma is compression positive.
    const double scale = -(1.0 - m.porosity) / v_inside;
    double skew2 = 0.0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double sym = 0.5 * (M[3 * i + j] + M[3 * j + i]) * scale;
        const double skew = 0.5 * (M[3 * i + j] - M[3 * j + i]) * scale;
        m.stress[3 * i + j] = sym;
        skew2 += skew * skew;
      }
    m.stress_asymmetry = std::sqrt(skew2);  // Frobenius norm of the skew part
  }
  return m;
}

std::vector<MeasurementSphere> default_measurement_spheres(double box_diameter,
                                                           double specimen_height,
                                                           double shear_plane_z, double radius) {
  if (!(box_diameter > 0.0) || !(specimen_height > 0.0))
    throw std::invalid_argument(
        "default_measurement_spheres: box diameter and specimen height must be positive");
  const double r = radius > 0.0 ? radius : kMeasurementSphereRadius;
  // Reading of Fig. 4.4 (a plan view, the figure itself is not in the text): msphere1 is "the
  // center of the specimen", msphere2 is "on the leading edge" and msphere3 "on the trailing
  // edge" of the shear direction; msphere4 and msphere5 are taken across it (+y, -y). Heights
  // are not given, so all five are put on the shear plane. The radial offset is not given
  // either: a quarter of the box diameter keeps the outer spheres inside the box (for the
  // 63.5 mm box, 3.9 mm from the wall, as far as the caps are from a sphere at mid-height).
  const double off = 0.25 * box_diameter;
  if (off + r > 0.5 * box_diameter || shear_plane_z - r < 0.0 ||
      shear_plane_z + r > specimen_height) {
    std::ostringstream s;
    s << "default_measurement_spheres: spheres of radius " << r << " m at z = " << shear_plane_z
      << " m, " << off << " m off the axis, do not fit in a specimen of diameter " << box_diameter
      << " m and height " << specimen_height << " m";
    throw InputError(s.str());
  }
  const double z = shear_plane_z;
  return {{{0.0, 0.0, z}, r},
          {{off, 0.0, z}, r},
          {{-off, 0.0, z}, r},
          {{0.0, off, z}, r},
          {{0.0, -off, z}, r}};
}

std::vector<ProfileBin> displacement_profile(const std::vector<Vec3>& before,
                                             const std::vector<Vec3>& after, double z_min,
                                             double z_max, int bins) {
  if (before.size() != after.size())
    throw std::invalid_argument("displacement_profile: " + std::to_string(before.size()) +
                                " positions before but " + std::to_string(after.size()) + " after");
  if (bins < 1) throw std::invalid_argument("displacement_profile: bins must be >= 1");
  if (!(z_max > z_min)) throw std::invalid_argument("displacement_profile: need z_max > z_min");
  const double width = (z_max - z_min) / bins;
  std::vector<ProfileBin> out(static_cast<std::size_t>(bins));
  for (int k = 0; k < bins; ++k) {
    out[k].z_low = z_min + k * width;
    out[k].z_high = k + 1 == bins ? z_max : z_min + (k + 1) * width;
  }
  for (std::size_t i = 0; i < before.size(); ++i) {
    const double z = before[i].z;
    if (!(z >= z_min && z <= z_max)) continue;
    int k = static_cast<int>((z - z_min) / width);
    k = std::min(std::max(k, 0), bins - 1);
    if (z < out[k].z_low && k > 0) --k;  // rounding at a bin limit: follow z_low <= z < z_high
    if (z >= out[k].z_high && k + 1 < bins) ++k;
    ++out[k].count;
    out[k].mean_displacement += after[i] - before[i];
  }
  for (ProfileBin& b : out)
    if (b.count > 0) b.mean_displacement *= 1.0 / static_cast<double>(b.count);
  return out;
}

std::vector<Vec3> positions_by_id(const ParticleData& p) {
  const std::size_t n = p.n_owned();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&p](std::size_t i, std::size_t j) { return p.id[i] < p.id[j]; });
  std::vector<Vec3> out;
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0 && p.id[order[k]] == p.id[order[k - 1]])
      throw std::invalid_argument("positions_by_id: duplicate particle id " +
                                  std::to_string(p.id[order[k]]));
    out.push_back(p.position(order[k]));
  }
  return out;
}

}  // namespace dem
