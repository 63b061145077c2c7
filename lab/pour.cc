#include "lab/pour.h"
#include "dem/constants.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <unordered_map>

#include "dem/errors.h"

namespace dem {

namespace {
}

double cloud_height_for(const CloudSpec& s, double solid_fraction) {
  double vol = 0.0;
  for (std::size_t k = 0; k < s.count; ++k) {
    const double r = s.radii[k % s.radii.size()];
    vol += 4.0 / 3.0 * kPi * r * r * r;
  }
  return vol / (solid_fraction * kPi * s.cylinder_radius * s.cylinder_radius);
}

ParticleData random_cloud_in_cylinder(const CloudSpec& s) {
  if (s.radii.empty()) throw InputError("particle cloud: no radii given");
  for (double r : s.radii)
    if (!(r > 0.0)) throw InputError("particle cloud: radii must be positive");
  const double r_max = *std::max_element(s.radii.begin(), s.radii.end());
  if (s.cylinder_radius <= r_max + s.gap)
    throw InputError("particle cloud: container radius is smaller than the largest sphere");
  // Sizes: equal numbers of each radius, placed largest first.
  std::vector<double> sizes(s.count);
  for (std::size_t k = 0; k < s.count; ++k) sizes[k] = s.radii[k % s.radii.size()];
  std::sort(sizes.begin(), sizes.end(), std::greater<double>());

  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double h = 2.0 * r_max + s.gap;
  auto key = [&](double x, double y, double z) {
    const auto ix = static_cast<std::int64_t>(std::floor(x / h)) + (1 << 20);
    const auto iy = static_cast<std::int64_t>(std::floor(y / h)) + (1 << 20);
    const auto iz = static_cast<std::int64_t>(std::floor(z / h)) + (1 << 20);
    return (iz << 42) | (iy << 21) | ix;
  };
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
  ParticleData p;
  p.reserve(s.count);
  constexpr int kTries = 2000;
  for (std::size_t k = 0; k < s.count; ++k) {
    const double r = sizes[k];
    const double rr = s.cylinder_radius - r - s.gap;
    bool placed = false;
    for (int t = 0; t < kTries && !placed; ++t) {
      const double rho = rr * std::sqrt(u(rng)), phi = 2.0 * kPi * u(rng);
      const Vec3 c{rho * std::cos(phi), rho * std::sin(phi),
                   s.z_min + r + (s.z_max - s.z_min - 2.0 * r) * u(rng)};
      bool clear = true;
      for (int dz = -1; dz <= 1 && clear; ++dz)
        for (int dy = -1; dy <= 1 && clear; ++dy)
          for (int dx = -1; dx <= 1 && clear; ++dx) {
            const auto it = grid.find(key(c.x + dx * h, c.y + dy * h, c.z + dz * h));
            if (it == grid.end()) continue;
            for (std::uint32_t j : it->second) {
              const double lim = r + p.radius[j] + s.gap;
              if (norm2(p.position(j) - c) < lim * lim) { clear = false; break; }
            }
          }
      if (!clear) continue;
      const std::size_t idx = p.add(s.first_id + static_cast<std::int64_t>(k), c, r, s.density, s.material);
      grid[key(c.x, c.y, c.z)].push_back(static_cast<std::uint32_t>(idx));
      placed = true;
    }
    if (!placed) {
      std::ostringstream m;
      m << "particle cloud: could place only " << k << " of " << s.count << " spheres in "
        << (s.z_max - s.z_min) << " m of height; about " << cloud_height_for(s, 0.3)
        << " m are needed";
      throw InputError(m.str());
    }
  }
  return p;
}

}  // namespace dem
