#pragma once
// Reader and writer of LAMMPS / LIGGGHTS data files as write_data writes them with atom_style
// sphere (LAMMPS) or granular (LIGGGHTS): an "Atoms" section of "id type diameter density
// x y z [ix iy iz]" and an optional "Velocities" section of "id vx vy vz wx wy wz".
// Gzip-compressed files are read transparently.
#include <string>

#include "dem/particles.h"
#include "dem/vec3.h"

namespace dem {

struct DataFileContents {
  ParticleData particles;  // in file order; radius = diameter / 2
  Vec3 box_lo, box_hi;     // from the xlo xhi / ylo yhi / zlo zhi header lines (0 if absent)
  int n_atom_types = 0;    // from the "atom types" header line (0 if absent)
};

// Largest overlap accepted by default between two spheres of a data file, as a fraction of
// the smaller radius (docs/design: overlaps over 5 % of a radius at start are nonsense for
// stiff grains; soft grains may need more).
constexpr double kDefaultMaxOverlapFraction = 0.05;
// Largest diameter (m) and coordinate magnitude (m) a data file may hold.
constexpr double kMaxDataDiameter = 10.0;
constexpr double kMaxDataCoordinate = 1.0e4;

// Reads a data file; atom type t gets material (t - 1) + material_of_type1. Throws
// InputError naming the file and line on a missing file, a malformed or inconsistent
// header or section, a duplicate or unknown atom id, a non-positive or absurd diameter
// (> kMaxDataDiameter) or density, a coordinate beyond kMaxDataCoordinate, two coinciding
// spheres, or two spheres overlapping by more than max_overlap_fraction of the smaller radius.
DataFileContents read_lammps_data(const std::string& path, int material_of_type1 = 0,
                                  double max_overlap_fraction = kDefaultMaxOverlapFraction);

// The same on the (uncompressed) text of a data file in memory; `path` names it in messages.
DataFileContents parse_lammps_data(const std::string& text, const std::string& path,
                                   int material_of_type1 = 0,
                                   double max_overlap_fraction = kDefaultMaxOverlapFraction);

// Writes the owned particles with fixed == 0 (the mobile spheres) as a data file that
// read_lammps_data reads back to the same values: atoms sorted by id, every number as the
// shortest decimal that reads back as the same double, diameter 2 r (exact), atom type material -
// material_of_type1 + 1, zero image flags, and a Velocities section. The density written
// for each sphere is the one whose mass density * 4/3 pi r^3 equals the sphere's mass
// (the nearest double to mass / volume if no double does). The box bounds are box_lo,
// box_hi widened to hold every sphere. Written to a temporary file and renamed, so a reader
// never sees half a file; throws InputError naming the file when it cannot be written or a
// material lies below material_of_type1.
void write_lammps_data(const std::string& path, const ParticleData& p, const Vec3& box_lo,
                       const Vec3& box_hi, const std::string& title, int material_of_type1 = 0);

}  // namespace dem
