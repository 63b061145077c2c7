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

// Reads a data file; atom type t gets material (t - 1) + material_of_type1. Throws
// InputError naming the file and line on a missing file, a malformed or inconsistent
// header or section, a duplicate or unknown atom id, or a non-positive diameter or density.
DataFileContents read_lammps_data(const std::string& path, int material_of_type1 = 0);

}  // namespace dem
