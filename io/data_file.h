#pragma once
// Reader for LAMMPS / LIGGGHTS data files written by write_data with atom_style
// granular (sphere): an "Atoms" section of "id type diameter density x y z [ix iy iz]"
// and an optional "Velocities" section of "id vx vy vz wx wy wz". Gzip-compressed files
// are read transparently.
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

}  // namespace dem
