#pragma once
// Specimen generation: a non-contacting random cloud of spheres in a vertical cylinder.
#include <cstdint>
#include <vector>

#include "dem/particles.h"

namespace dem {

struct CloudSpec {
  std::vector<double> radii;       // equal numbers of each radius (m)
  std::size_t count = 0;           // total number of spheres
  double density = 0.0;            // kg/m3
  int material = 0;
  double cylinder_radius = 0.0;    // m, axis along z through (0, 0)
  double z_min = 0.0, z_max = 0.0; // height range of the cloud (m)
  double gap = 0.0;                // minimum surface gap between spheres and to the wall (m)
  std::uint64_t seed = 1;
  std::int64_t first_id = 0;
};

// Random sequential placement, largest spheres first. Throws InputError if the spheres do
// not fit, saying how tall the cloud would need to be.
ParticleData random_cloud_in_cylinder(const CloudSpec& spec);

// Height of a cylinder of radius R that holds the spheres at the given solid fraction.
double cloud_height_for(const CloudSpec& spec, double solid_fraction);

}  // namespace dem
