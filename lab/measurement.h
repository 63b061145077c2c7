#pragma once
// Local measurements in a specimen: void ratio and average stress in measurement spheres
// (PFC3D-style), and incremental displacement profiles over the specimen height.
#include <array>
#include <cstddef>
#include <vector>

#include "dem/contact_record.h"
#include "dem/particles.h"
#include "dem/vec3.h"

namespace dem {

// Volume (m3) of the intersection of two spheres of radii R and r whose centres are d apart:
// 0 when d >= R + r, the smaller sphere's volume when one contains the other.
double sphere_intersection_volume(double R, double r, double d);

struct MeasurementSphere {
  Vec3 centre;
  double radius = 0.0;  // m
};

struct SphereMeasurement {
  double void_ratio = 0.0;    // e = (V - V_solid) / V_solid (infinite when V_solid = 0)
  double porosity = 0.0;      // n = 1 - V_solid / V
  double solid_volume = 0.0;  // V_solid: sum over particles of their part inside the sphere (m3)
  std::size_t n_particles_in = 0;  // owned particles whose centres lie inside the sphere
  // Average stress tensor, row-major (Pa), symmetrised, compression positive: this is the
  // negative of the Cauchy stress (tension positive), so an isotropic compressive load p
  // reads stress = diag(p, p, p).
  std::array<double, 9> stress{};
  // Frobenius norm of the skew part of the tensor before symmetrisation (Pa).
  double stress_asymmetry = 0.0;
  std::size_t n_contacts = 0;  // contact records with at least one particle centre inside
};

// Void ratio, porosity and average stress in sphere s.
//
// Particles: owned particles [0, n_owned()) of p. Ghosts are used only to find the radius of
// a contact partner; they neither add volume nor stress (each rank measures its own
// particles). Contacts: every contact once, as Simulation::contact_records() gives them;
// for a particle pair a and b are the two centres and the record's force acts on the particle
// at a (the particle at b takes the negative); for a wall contact a is the particle centre and
// b the contact point on the wall. Record ends are matched to particles by bitwise equality of
// the centre coordinates (records copy positions), so records must come from the same state
// as p. Throws std::invalid_argument when a record end near the sphere matches no particle,
// when two nearby particles share one position, or when the sphere radius is not positive.
//
// A small API addition would make the position lookup unnecessary: particle indices i, j in
// ContactForceRecord (j = -1 for a wall), filled by Simulation::pair_forces and wall_contact.
SphereMeasurement measure(const MeasurementSphere& s, const ParticleData& p,
                          const std::vector<ContactForceRecord>& contacts);

// The five measurement spheres (radius 12 mm) of the reference dissertation, Chapter 4,
// Fig. 4.4, for a cylindrical box of the given inner diameter with its axis along z through
// (0, 0), the specimen between z = 0 and specimen_height, and shear along x. Order:
// [0] msphere1, specimen centre (on the axis at the shear plane);
// [1] msphere2, leading edge (+x, the direction in which the bottom half moves);
// [2] msphere3, trailing edge (-x);
// [3] msphere4 (+y) and [4] msphere5 (-y), across the shear direction.
// All lie at z = shear_plane_z; the outer four are box_diameter / 4 from the axis.
// Throws std::invalid_argument for non-positive sizes or when the spheres do not fit inside
// the specimen.
std::vector<MeasurementSphere> default_measurement_spheres(double box_diameter,
                                                           double specimen_height,
                                                           double shear_plane_z,
                                                           double radius = 0.0);

struct ProfileBin {
  double z_low = 0.0, z_high = 0.0;  // bin limits (m)
  std::size_t count = 0;             // particles whose height in `before` falls in the bin
  Vec3 mean_displacement;            // mean of after - before over those particles (m)
};

// Incremental displacement profile: particles binned by their height in `before` into `bins`
// equal bins over [z_min, z_max] (z = z_max goes to the top bin; particles outside are
// ignored), with the mean displacement after - before per bin (zero for an empty bin).
// before[i] and after[i] are the same particle (e.g. both from positions_by_id). Throws
// std::invalid_argument when the sizes differ, bins < 1 or z_max <= z_min.
std::vector<ProfileBin> displacement_profile(const std::vector<Vec3>& before,
                                             const std::vector<Vec3>& after, double z_min,
                                             double z_max, int bins);

// Positions of the owned particles ordered by ascending id. Throws std::invalid_argument on
// duplicate ids.
std::vector<Vec3> positions_by_id(const ParticleData& p);

}  // namespace dem
